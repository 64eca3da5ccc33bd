//! The (v, Omega) stability map of the paper's Figure 3: the largest real part of the
//! eigenvalues on a grid, rows of constant Omega solved in parallel.

use super::eigen::SweepSpectrum;
use super::grid::Grid;
use crate::model::{Gimbal, LinearPlant};
use rayon::prelude::*;

/// The map: `max_real_part_per_s[r * speeds.points + c]` is at `rotor.at(r)`, `speeds.at(c)`.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityMap {
    pub gimbal: Gimbal,
    pub speeds_m_s: Grid,
    pub rotor_rad_s: Grid,
    pub max_real_part_per_s: Vec<f64>,
}

impl StabilityMap {
    pub fn at(&self, rotor_index: usize, speed_index: usize) -> f64 {
        self.max_real_part_per_s[rotor_index * self.speeds_m_s.points + speed_index]
    }
}

/// Computes the map on all cores; `on_row` is called once per finished row (a progress bar).
pub fn stability_map(
    plant: &LinearPlant,
    gimbal: Gimbal,
    speeds_m_s: Grid,
    rotor_rad_s: Grid,
    on_row: impl Fn() + Sync,
) -> StabilityMap {
    let mut values = vec![0.0; speeds_m_s.points * rotor_rad_s.points];
    values
        .par_chunks_mut(speeds_m_s.points)
        .enumerate()
        .for_each_init(SweepSpectrum::default, |spectrum, (row, out)| {
            spectrum.restart();
            let omega = rotor_rad_s.at(row);
            for (col, slot) in out.iter_mut().enumerate() {
                *slot = spectrum.max_real_part(plant, gimbal, speeds_m_s.at(col), omega);
            }
            on_row();
        });
    StabilityMap {
        gimbal,
        speeds_m_s,
        rotor_rad_s,
        max_real_part_per_s: values,
    }
}
