//! The hunting boundary: every speed interval where the linear plant is unstable, how strongly,
//! and how much a disturbance would grow while the roller is driven across it. The critical
//! speed is the lowest crossing whose interval amplifies beyond a threshold; weaker intervals
//! below it are islands, listed rather than hidden. [`super::critical`] keeps the first
//! crossing of any eigenvalue (the old definition, by name `first-crossing`).

use super::critical::{SearchError, SpeedSearch};
use super::eigen::{SweepSpectrum, leading_eigenvalue};
use super::mode::{Mode, growth_by_mode, inertia, leading_mode};
use crate::model::RigModel;
use crate::model::rig::Setup;

/// Points of the amplification integral and the peak search inside each interval.
const INTERVAL_POINTS: usize = 200;

/// Which definition of the critical speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Definition {
    /// The lowest crossing into an interval that amplifies beyond the threshold.
    HuntingBoundary,
    /// The lowest speed where any eigenvalue crosses zero (islands included).
    FirstCrossing,
    /// The lowest speed where a rig held there sees a disturbance grow more than the
    /// threshold within the dwell: growth rate above `ln(amplification) / dwell`.
    ConstantSpeed,
}

impl Definition {
    pub fn name(self) -> &'static str {
        match self {
            Self::HuntingBoundary => "hunting-boundary",
            Self::FirstCrossing => "first-crossing",
            Self::ConstantSpeed => "constant-speed",
        }
    }
}

/// How an interval is judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judgement {
    /// The roller's acceleration while crossing an interval, m/s^2.
    pub acceleration_m_s2: f64,
    /// An interval counts as hunting when a disturbance grows at least this many times
    /// crossing it at `acceleration_m_s2` (or when it is still unstable at the search's top).
    pub amplification: f64,
    /// How long a rig is held at one speed, s (`analysis.dwell-s`): the constant-speed view.
    pub dwell_s: f64,
}

impl Judgement {
    /// The growth rate above which a rig held at one speed for the dwell sees a disturbance
    /// grow more than the threshold, 1/s.
    pub fn constant_speed_growth_per_s(&self) -> f64 {
        self.amplification.ln() / self.dwell_s
    }
}

/// One speed interval with a positive growth rate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct UnstableInterval {
    /// Where the growth rate crosses zero upwards, m/s (the search's minimum if unstable there).
    pub from_m_s: f64,
    /// Where it turns negative again, m/s (the search's maximum if it never does).
    pub to_m_s: f64,
    /// Still unstable at the search's top: the rig can run inside it for as long as it likes.
    pub open_ended: bool,
    /// Largest growth rate in the interval, 1/s, and where.
    pub peak_growth_per_s: f64,
    pub peak_at_m_s: f64,
    /// The unstable mode's frequency at the peak, Hz.
    pub frequency_hz: f64,
    /// ln of the amplification of a disturbance crossing the interval at the judged
    /// acceleration: the integral of the growth rate over speed divided by the acceleration.
    pub log_amplification: f64,
    /// `exp(log_amplification)` (infinite beyond f64).
    pub amplification: f64,
    /// Counts as hunting under the judgement (not an island).
    pub hunting: bool,
    /// At the peak, for a rig held at that speed: the time a disturbance takes to grow e
    /// times, s (`1 / peak_growth_per_s`) ...
    pub e_folding_s: f64,
    /// ... ln of its growth over the judged dwell (`peak_growth_per_s * dwell_s`) ...
    pub log_dwell_growth: f64,
    /// ... and that growth (infinite beyond f64).
    pub dwell_growth: f64,
    /// Which body's mode is unstable at the peak.
    pub mode: Mode,
}

/// All unstable intervals in the searched range and the two critical speeds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Boundary {
    pub intervals: Vec<UnstableInterval>,
    /// The lowest crossing of any eigenvalue (`first-crossing`).
    pub first_crossing_m_s: Option<f64>,
    /// The lowest crossing into a hunting interval (`hunting-boundary`).
    pub hunting_boundary_m_s: Option<f64>,
    /// The hunting mode's frequency at the boundary, Hz.
    pub hunting_frequency_hz: Option<f64>,
    /// The lowest speed where the growth rate exceeds the constant-speed threshold
    /// (`constant-speed`), and the leading mode's frequency there, Hz.
    pub constant_speed_m_s: Option<f64>,
    pub constant_speed_frequency_hz: Option<f64>,
}

impl Boundary {
    /// The intervals below the hunting boundary that do not amplify enough to count.
    pub fn islands(&self) -> impl Iterator<Item = &UnstableInterval> {
        let below = self.hunting_boundary_m_s.unwrap_or(f64::INFINITY);
        self.intervals
            .iter()
            .filter(move |i| !i.hunting && i.from_m_s < below)
    }

    pub fn critical_m_s(&self, definition: Definition) -> Option<f64> {
        match definition {
            Definition::HuntingBoundary => self.hunting_boundary_m_s,
            Definition::FirstCrossing => self.first_crossing_m_s,
            Definition::ConstantSpeed => self.constant_speed_m_s,
        }
    }
}

/// Every unstable interval of `setup` in `search`'s range, judged by `judgement`.
pub fn hunting_boundary(
    model: &RigModel,
    setup: &Setup,
    search: &SpeedSearch,
    judgement: &Judgement,
) -> Result<Boundary, SearchError> {
    let growth = |v: f64| -> Result<f64, SearchError> {
        let g = leading_eigenvalue(model, setup, v).re;
        if g.is_nan() {
            Err(SearchError::NoSpectrum { speed_m_s: v })
        } else {
            Ok(g)
        }
    };
    let n = search.points.max(2);
    let at =
        |i: usize| search.min_m_s + (search.max_m_s - search.min_m_s) * i as f64 / (n - 1) as f64;
    // Refines a sign change of the growth rate between a and b (growth(a) and growth(b) of
    // opposite signs) by bisection.
    let crossing = |mut a: f64, mut b: f64| -> Result<f64, SearchError> {
        let a_unstable = growth(a)? >= 0.0;
        while (b - a).abs() > search.tolerance_m_s {
            let mid = 0.5 * (a + b);
            if (growth(mid)? >= 0.0) == a_unstable {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok(0.5 * (a + b))
    };

    let held = judgement.constant_speed_growth_per_s();
    let mut edges = Vec::new();
    let g0 = growth(search.min_m_s)?;
    let mut previous = (search.min_m_s, g0 >= 0.0);
    let mut start = previous.1.then_some(search.min_m_s);
    let mut constant_speed_m_s = (g0 >= held).then_some(search.min_m_s);
    for i in 1..n {
        let v = at(i);
        let g = growth(v)?;
        let unstable = g >= 0.0;
        if constant_speed_m_s.is_none() && g >= held {
            // The first scan point above the threshold: bisect growth - threshold below it.
            let (mut a, mut b) = (previous.0, v);
            while (b - a).abs() > search.tolerance_m_s {
                let mid = 0.5 * (a + b);
                if growth(mid)? >= held {
                    b = mid;
                } else {
                    a = mid;
                }
            }
            constant_speed_m_s = Some(0.5 * (a + b));
        }
        if unstable != previous.1 {
            let edge = crossing(previous.0, v)?;
            match start.take() {
                None => start = Some(edge),
                Some(from) => edges.push((from, edge, false)),
            }
        }
        previous = (v, unstable);
    }
    if let Some(from) = start {
        edges.push((from, search.max_m_s, true));
    }

    let mut intervals = Vec::with_capacity(edges.len());
    for (from_m_s, to_m_s, open_ended) in edges {
        intervals.push(judge(
            model, setup, from_m_s, to_m_s, open_ended, judgement,
        )?);
    }
    if intervals.is_empty() && constant_speed_m_s.is_none() {
        return Err(SearchError::NoCrossing {
            min_m_s: search.min_m_s,
            max_m_s: search.max_m_s,
        });
    }
    let first_crossing_m_s = intervals.first().map(|i| i.from_m_s);
    let hunting = intervals.iter().find(|i| i.hunting);
    let hunting_frequency_hz = hunting
        .map(|i| leading_eigenvalue(model, setup, i.from_m_s).im.abs() / std::f64::consts::TAU);
    let constant_speed_frequency_hz = constant_speed_m_s
        .map(|v| leading_eigenvalue(model, setup, v).im.abs() / std::f64::consts::TAU);
    Ok(Boundary {
        first_crossing_m_s,
        hunting_boundary_m_s: hunting.map(|i| i.from_m_s),
        hunting_frequency_hz,
        constant_speed_m_s,
        constant_speed_frequency_hz,
        intervals,
    })
}

/// Peak growth and amplification of one interval (trapezoidal rule on INTERVAL_POINTS
/// points, the growth rate clipped at zero at the edges).
fn judge(
    model: &RigModel,
    setup: &Setup,
    from_m_s: f64,
    to_m_s: f64,
    open_ended: bool,
    judgement: &Judgement,
) -> Result<UnstableInterval, SearchError> {
    let step = (to_m_s - from_m_s) / (INTERVAL_POINTS - 1) as f64;
    let mut integral = 0.0;
    let mut peak = (f64::NEG_INFINITY, from_m_s, 0.0);
    let mut last = 0.0_f64;
    for k in 0..INTERVAL_POINTS {
        let v = from_m_s + step * k as f64;
        let mode = leading_eigenvalue(model, setup, v);
        if mode.re.is_nan() {
            return Err(SearchError::NoSpectrum { speed_m_s: v });
        }
        let g = mode.re.max(0.0);
        if k > 0 {
            integral += 0.5 * (g + last) * step;
        }
        if mode.re > peak.0 {
            peak = (mode.re, v, mode.im.abs() / std::f64::consts::TAU);
        }
        last = g;
    }
    let log_amplification = integral / judgement.acceleration_m_s2;
    let log_dwell_growth = peak.0 * judgement.dwell_s;
    Ok(UnstableInterval {
        mode: leading_mode(model, setup, peak.1).0,
        e_folding_s: 1.0 / peak.0,
        log_dwell_growth,
        dwell_growth: log_dwell_growth.exp(),
        from_m_s,
        to_m_s,
        open_ended,
        peak_growth_per_s: peak.0,
        peak_at_m_s: peak.1,
        frequency_hz: peak.2,
        log_amplification,
        amplification: log_amplification.exp(),
        hunting: open_ended || log_amplification >= judgement.amplification.ln(),
    })
}

/// A coarse scan for many models: each body's growth rate from the characteristic polynomial
/// with warm-started roots, its roots sorted by mode shape ([`growth_by_mode`]), and each
/// body's unstable runs judged on their own: a run amplifies only where its mode leads (has
/// the largest real part), so a gimbal run that stays weakly unstable after the wheelset's
/// mode has taken over never inherits the hunting mode's amplification (a run still open at
/// the top of the range counts as hunting for the wheelset's mode only). Stopped as soon as the boundary is
/// known. Islands narrower than `step_m_s` can be missed (they do not move the boundary unless
/// they amplify).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FastScan {
    pub min_m_s: f64,
    pub max_m_s: f64,
    pub step_m_s: f64,
    pub tolerance_m_s: f64,
}

/// What the fast scan found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FastBoundary {
    pub first_crossing_m_s: Option<f64>,
    pub hunting_boundary_m_s: Option<f64>,
    /// The mode whose run sets the boundary.
    pub mode: Option<Mode>,
    /// Closed runs below the boundary that did not amplify enough.
    pub islands: u32,
}

/// The hunting boundary of `setup` by [`FastScan`], judged by mode. NaN growth (no spectrum)
/// counts as stable.
pub fn fast_hunting_boundary(
    model: &RigModel,
    setup: &Setup,
    scan: &FastScan,
    judgement: &Judgement,
) -> FastBoundary {
    const MODES: [Mode; 2] = [Mode::Wheelset, Mode::Gimbal];
    let inertia = inertia(model);
    let mut sweep = SweepSpectrum::default();
    let mut probe = SweepSpectrum::default();
    let growth = |spectrum: &mut SweepSpectrum, v: f64| {
        let op = model.operating(setup, v);
        growth_by_mode(
            spectrum,
            &model.plant,
            op.gimbal,
            v,
            op.rotor_rad_s,
            &inertia,
        )
    };
    let threshold = judgement.amplification.ln() * judgement.acceleration_m_s2;
    let points = ((scan.max_m_s - scan.min_m_s) / scan.step_m_s)
        .ceil()
        .max(1.0) as usize;
    let at = |i: usize| (scan.min_m_s + scan.step_m_s * i as f64).min(scan.max_m_s);
    let mut found = FastBoundary::default();
    let mut previous = (scan.min_m_s, growth(&mut sweep, scan.min_m_s));
    // Each body's current unstable run: where it started and its growth integral so far.
    let mut runs: [Option<(f64, f64)>; 2] = [None; 2];
    for (run, g) in runs.iter_mut().zip(previous.1) {
        if g >= 0.0 {
            *run = Some((scan.min_m_s, 0.0));
            found.first_crossing_m_s = Some(scan.min_m_s);
        }
    }
    // The lowest run start that amplified beyond the threshold, and its body; where the runs
    // that did not started.
    let mut best: Option<(f64, Mode)> = None;
    let mut island_starts: Vec<f64> = Vec::new();
    let better = |from: f64, k: usize, best: &mut Option<(f64, Mode)>| {
        if best.is_none_or(|(b, _)| from < b) {
            *best = Some((from, MODES[k]));
        }
    };
    for i in 1..=points {
        let v = at(i);
        let g = growth(&mut sweep, v);
        // A body's run amplifies only where its mode leads (the largest real part): where the
        // other's mode is the faster-growing one, the disturbance is that mode's.
        let leads = |k: usize, g: &[f64; 2]| g[k] >= g[1 - k];
        for k in 0..2 {
            let counts = |x: f64, g: &[f64; 2]| if leads(k, g) { x.max(0.0) } else { 0.0 };
            let (was, now) = (previous.1[k] >= 0.0, g[k] >= 0.0);
            if was != now {
                probe.restart();
                let (mut a, mut b) = (previous.0, v);
                while b - a > scan.tolerance_m_s {
                    let mid = 0.5 * (a + b);
                    if (growth(&mut probe, mid)[k] >= 0.0) == was {
                        a = mid;
                    } else {
                        b = mid;
                    }
                }
                let edge = 0.5 * (a + b);
                if now {
                    if found.first_crossing_m_s.is_none_or(|f| edge < f) {
                        found.first_crossing_m_s = Some(edge);
                    }
                    runs[k] = Some((edge, 0.5 * counts(g[k], &g) * (v - edge)));
                } else if let Some((from, integral)) = runs[k].take() {
                    let integral =
                        integral + 0.5 * counts(previous.1[k], &previous.1) * (edge - previous.0);
                    if integral >= threshold {
                        better(from, k, &mut best);
                    } else {
                        island_starts.push(from);
                    }
                }
            } else if let Some((_, integral)) = runs[k].as_mut() {
                *integral += 0.5
                    * (counts(g[k], &g) + counts(previous.1[k], &previous.1))
                    * (v - previous.0);
            }
            // Open at the top: the wheelset's hunting mode counts (a rig can run in it for as
            // long as it likes); the gimbal's weak growth counts only by its amplification.
            if let Some((from, integral)) = runs[k]
                && (integral >= threshold || (i == points && MODES[k] == Mode::Wheelset))
            {
                better(from, k, &mut best);
                runs[k] = None;
            }
        }
        // Known once no open run of either body started below the best.
        if let Some((b, _)) = best
            && runs.iter().flatten().all(|(from, _)| *from >= b)
        {
            break;
        }
        previous = (v, g);
    }
    found.hunting_boundary_m_s = best.map(|b| b.0);
    found.mode = best.map(|b| b.1);
    // Islands below the boundary only (a run may close before a lower one amplifies).
    let below = found.hunting_boundary_m_s.unwrap_or(f64::INFINITY);
    found.islands = island_starts.iter().filter(|&&from| from < below).count() as u32;
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::rig::Rotor;
    use crate::model::{CoefficientSet, Gimbal, GyroParams, WheelsetParams};

    /// The fast scan finds the boundary, the first crossing and the islands the eigenvalue
    /// path finds where each unstable interval is one mode's (passive n = 6, 7, driven at
    /// 400 rad/s, clamped). At n = 7.5 the eigenvalue path's interval from 2.90 m/s starts with
    /// the gimbal's weak growth and inherits the wheelset's hunting above it; judged by mode,
    /// the boundary is where the wheelset's own run amplifies.
    #[test]
    fn fast_scan_agrees_with_the_eigenvalue_path() {
        let model = RigModel::new(
            WheelsetParams::default(),
            GyroParams::default(),
            CoefficientSet::Physical,
            0.1,
        );
        let judgement = Judgement {
            acceleration_m_s2: 1.0,
            amplification: 10.0,
            dwell_s: 60.0,
        };
        let search = SpeedSearch::default();
        let scan = FastScan {
            min_m_s: search.min_m_s,
            max_m_s: search.max_m_s,
            step_m_s: 0.02,
            tolerance_m_s: 1e-9,
        };
        let setups = [
            Setup::passive(6.0),
            Setup::passive(7.0),
            Setup {
                gimbal: Gimbal::Free,
                rotor: Rotor::Driven { rotor_rad_s: 400.0 },
                gear_ratio: 6.0,
            },
            Setup::LOCKED,
        ];
        for setup in setups {
            let slow = hunting_boundary(&model, &setup, &search, &judgement).unwrap();
            let fast = fast_hunting_boundary(&model, &setup, &scan, &judgement);
            let close = |a: Option<f64>, b: Option<f64>| match (a, b) {
                (Some(a), Some(b)) => (a - b).abs() < 1e-7,
                _ => a == b,
            };
            assert!(
                close(fast.hunting_boundary_m_s, slow.hunting_boundary_m_s),
                "{setup:?}: {fast:?} vs {slow:?}"
            );
            assert!(
                close(fast.first_crossing_m_s, slow.first_crossing_m_s),
                "{setup:?}"
            );
            assert_eq!(fast.islands as usize, slow.islands().count(), "{setup:?}");
        }
        let merged = Setup::passive(7.5);
        let slow = hunting_boundary(&model, &merged, &search, &judgement).unwrap();
        let fast = fast_hunting_boundary(&model, &merged, &scan, &judgement);
        let (s, f) = (
            slow.hunting_boundary_m_s.unwrap(),
            fast.hunting_boundary_m_s.unwrap(),
        );
        assert!(
            s < 2.95 && f > 3.2,
            "n = 7.5: {s} (largest real part) vs {f} (by mode)"
        );
        assert_eq!(fast.mode, Some(Mode::Wheelset));
    }
}
