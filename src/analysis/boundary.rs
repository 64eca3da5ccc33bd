//! The hunting boundary, judged by mode: every speed interval where one body's mode is
//! unstable (the wheelset's hunting or the gimbal's roll, by the mode shape's kinetic energy,
//! [`super::mode`]), how strongly, and how much a disturbance of that mode would grow while the
//! roller is driven across it. The critical speed is the lowest crossing of the wheelset's mode
//! into an interval that amplifies beyond a threshold (or is still unstable at the search's
//! top). The gimbal's instabilities never set it: they are listed apart as gimbal-mode growth,
//! with the damping that removes them. [`super::critical`] keeps the first crossing of any
//! eigenvalue (by name `first-crossing`).

use super::critical::{SearchError, SpeedSearch};
use super::eigen::SweepSpectrum;
use super::mode::{MODES, Mode, ModeRoot, growth_by_mode, inertia, roots_by_mode};
use crate::model::RigModel;
use crate::model::rig::Setup;

/// Points of the amplification integral and the peak search inside each interval.
const INTERVAL_POINTS: usize = 200;

/// Points of a gimbal interval that must all be stable for a damping factor to remove it.
const REMOVAL_POINTS: usize = 400;

/// The largest gimbal-damping factor tried; beyond it the instability is "not removed".
const MAX_DAMPING_FACTOR: f64 = 100.0;

/// Which definition of the critical speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Definition {
    /// By mode: the lowest crossing of the wheelset's (hunting) mode into an interval that
    /// amplifies beyond the threshold.
    HuntingBoundary,
    /// The lowest speed where any eigenvalue crosses zero (the largest real part; gimbal-mode
    /// islands included).
    FirstCrossing,
    /// A dwell-growth rule: the lowest speed where the largest real part reaches
    /// `ln(amplification) / dwell`. Non-conservative for hunting.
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

    /// What the definition is, for the line beside its number.
    pub fn meaning(self) -> &'static str {
        match self {
            Self::HuntingBoundary => {
                "by mode: the wheelset's hunting mode crosses into an amplifying interval"
            }
            Self::FirstCrossing => {
                "the largest real part's first zero crossing, whichever mode it is"
            }
            Self::ConstantSpeed => {
                "a dwell-growth rule (a disturbance held there grows past the threshold within the dwell): a detection rule, non-conservative for hunting"
            }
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

/// One speed interval where one body's mode has a positive growth rate.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct UnstableInterval {
    /// Which body's mode is unstable in it.
    pub mode: Mode,
    /// Where the mode's growth rate crosses zero upwards, m/s (the search's minimum if unstable
    /// there).
    pub from_m_s: f64,
    /// Where it turns negative again, m/s (the search's maximum if it never does).
    pub to_m_s: f64,
    /// Still unstable at the search's top: the rig can run inside it for as long as it likes.
    pub open_ended: bool,
    /// The mode's largest growth rate in the interval, 1/s, and where.
    pub peak_growth_per_s: f64,
    pub peak_at_m_s: f64,
    /// The mode's frequency at the peak, Hz.
    pub frequency_hz: f64,
    /// ln of the amplification of a disturbance of this mode crossing the interval at the
    /// judged acceleration: the integral of its growth rate over speed divided by the
    /// acceleration.
    pub log_amplification: f64,
    /// `exp(log_amplification)` (infinite beyond f64).
    pub amplification: f64,
    /// The wheelset's mode and amplifying (or open-ended): hunting. Never the gimbal's.
    pub hunting: bool,
    /// At the peak, for a rig held at that speed: the time a disturbance takes to grow e
    /// times, s (`1 / peak_growth_per_s`) ...
    pub e_folding_s: f64,
    /// ... ln of its growth over the judged dwell (`peak_growth_per_s * dwell_s`) ...
    pub log_dwell_growth: f64,
    /// ... and that growth (infinite beyond f64).
    pub dwell_growth: f64,
    /// The gimbal's mode only: the smallest factor on the gimbal damping `c_xi` that leaves the
    /// mode stable at every point of the interval; None for the wheelset, or when even
    /// [`MAX_DAMPING_FACTOR`] does not.
    pub removing_damping_factor: Option<f64>,
}

/// All unstable intervals in the searched range, by mode, and the critical speeds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Boundary {
    /// Both modes' intervals, ordered by their lower edge.
    pub intervals: Vec<UnstableInterval>,
    /// The lowest crossing of any eigenvalue (`first-crossing`).
    pub first_crossing_m_s: Option<f64>,
    /// The lowest crossing of the wheelset's mode into a hunting interval (`hunting-boundary`).
    pub hunting_boundary_m_s: Option<f64>,
    /// The wheelset mode's frequency at the boundary, Hz.
    pub hunting_frequency_hz: Option<f64>,
    /// The lowest speed where the largest growth rate exceeds the constant-speed threshold
    /// (`constant-speed`), the leading mode's frequency there, Hz, and that mode.
    pub constant_speed_m_s: Option<f64>,
    pub constant_speed_frequency_hz: Option<f64>,
    pub constant_speed_mode: Option<Mode>,
    /// Each gimbal interval that starts below the hunting boundary, cut at the boundary (whole
    /// without one) and judged on that part alone: what a rig held below hunting meets.
    pub gimbal_below: Vec<UnstableInterval>,
}

impl Boundary {
    /// The intervals below the hunting boundary that do not count as hunting: the wheelset's
    /// weak islands and every gimbal-mode instability there.
    pub fn islands(&self) -> impl Iterator<Item = &UnstableInterval> {
        let below = self.hunting_boundary_m_s.unwrap_or(f64::INFINITY);
        self.intervals
            .iter()
            .filter(move |i| !i.hunting && i.from_m_s < below)
    }

    /// One body's intervals.
    pub fn of_mode(&self, mode: Mode) -> impl Iterator<Item = &UnstableInterval> {
        self.intervals.iter().filter(move |i| i.mode == mode)
    }

    /// The strongest gimbal-mode growth below the hunting boundary ([`Self::gimbal_below`]):
    /// the one a rig held below hunting would meet.
    pub fn strongest_gimbal_below(&self) -> Option<&UnstableInterval> {
        self.gimbal_below
            .iter()
            .max_by(|a, b| a.peak_growth_per_s.total_cmp(&b.peak_growth_per_s))
    }

    pub fn critical_m_s(&self, definition: Definition) -> Option<f64> {
        match definition {
            Definition::HuntingBoundary => self.hunting_boundary_m_s,
            Definition::FirstCrossing => self.first_crossing_m_s,
            Definition::ConstantSpeed => self.constant_speed_m_s,
        }
    }
}

/// Each body's leading root at `v`, or the error naming the speed where there is no spectrum.
fn modes_at(model: &RigModel, setup: &Setup, v: f64) -> Result<[ModeRoot; 2], SearchError> {
    let roots = roots_by_mode(model, setup, v);
    if roots.iter().any(|r| r.growth_per_s.is_nan()) {
        Err(SearchError::NoSpectrum { speed_m_s: v })
    } else {
        Ok(roots)
    }
}

/// The largest growth rate of both bodies.
fn leading(roots: &[ModeRoot; 2]) -> ModeRoot {
    if roots[0].growth_per_s >= roots[1].growth_per_s {
        roots[0]
    } else {
        roots[1]
    }
}

/// Every unstable interval of each mode of `setup` in `search`'s range, judged by `judgement`.
pub fn hunting_boundary(
    model: &RigModel,
    setup: &Setup,
    search: &SpeedSearch,
    judgement: &Judgement,
) -> Result<Boundary, SearchError> {
    let n = search.points.max(2);
    let at =
        |i: usize| search.min_m_s + (search.max_m_s - search.min_m_s) * i as f64 / (n - 1) as f64;
    let scan: Vec<(f64, [ModeRoot; 2])> = (0..n)
        .map(|i| modes_at(model, setup, at(i)).map(|r| (at(i), r)))
        .collect::<Result<_, _>>()?;
    let bisect = |mut a: f64, mut b: f64, above: &dyn Fn(&[ModeRoot; 2]) -> bool| {
        let a_above = above(&modes_at(model, setup, a)?);
        while (b - a).abs() > search.tolerance_m_s {
            let mid = 0.5 * (a + b);
            if above(&modes_at(model, setup, mid)?) == a_above {
                a = mid;
            } else {
                b = mid;
            }
        }
        Ok::<f64, SearchError>(0.5 * (a + b))
    };

    // The constant-speed rule on the largest growth rate, whichever mode it is.
    let held = judgement.constant_speed_growth_per_s();
    let over = |r: &[ModeRoot; 2]| leading(r).growth_per_s >= held;
    let constant_speed_m_s = match scan.iter().position(|(_, r)| over(r)) {
        None => None,
        Some(0) => Some(search.min_m_s),
        Some(i) => Some(bisect(scan[i - 1].0, scan[i].0, &over)?),
    };

    let mut intervals = Vec::new();
    for mode in MODES {
        let k = mode.index();
        let unstable = move |r: &[ModeRoot; 2]| r[k].growth_per_s >= 0.0;
        let mut start = unstable(&scan[0].1).then_some(search.min_m_s);
        for pair in scan.windows(2) {
            let ((a, ra), (b, rb)) = (pair[0], pair[1]);
            if unstable(&ra) != unstable(&rb) {
                let edge = bisect(a, b, &unstable)?;
                match start.take() {
                    None => start = Some(edge),
                    Some(from) => {
                        intervals.push(judge(model, setup, mode, from, edge, false, judgement)?)
                    }
                }
            }
        }
        if let Some(from) = start {
            intervals.push(judge(
                model,
                setup,
                mode,
                from,
                search.max_m_s,
                true,
                judgement,
            )?);
        }
    }
    intervals.sort_by(|a, b| a.from_m_s.total_cmp(&b.from_m_s));
    if intervals.is_empty() && constant_speed_m_s.is_none() {
        return Err(SearchError::NoCrossing {
            min_m_s: search.min_m_s,
            max_m_s: search.max_m_s,
        });
    }
    let first_crossing_m_s = intervals.first().map(|i| i.from_m_s);
    let hunting_boundary_m_s = intervals.iter().find(|i| i.hunting).map(|i| i.from_m_s);
    let hunting_frequency_hz = match hunting_boundary_m_s {
        Some(v) => Some(modes_at(model, setup, v)?[Mode::Wheelset.index()].frequency_hz),
        None => None,
    };
    let (constant_speed_frequency_hz, constant_speed_mode) = match constant_speed_m_s {
        Some(v) => {
            let roots = modes_at(model, setup, v)?;
            let mode = if roots[0].growth_per_s >= roots[1].growth_per_s {
                Mode::Wheelset
            } else {
                Mode::Gimbal
            };
            (Some(leading(&roots).frequency_hz), Some(mode))
        }
        None => (None, None),
    };
    let mut gimbal_below = Vec::new();
    for i in intervals.iter().filter(|i| i.mode == Mode::Gimbal) {
        let below = hunting_boundary_m_s.unwrap_or(f64::INFINITY);
        if i.from_m_s < below {
            let (to_m_s, open_ended) = if i.to_m_s > below {
                (below, false)
            } else {
                (i.to_m_s, i.open_ended)
            };
            gimbal_below.push(judge(
                model,
                setup,
                Mode::Gimbal,
                i.from_m_s,
                to_m_s,
                open_ended,
                judgement,
            )?);
        }
    }
    Ok(Boundary {
        gimbal_below,
        first_crossing_m_s,
        hunting_boundary_m_s,
        hunting_frequency_hz,
        constant_speed_m_s,
        constant_speed_frequency_hz,
        constant_speed_mode,
        intervals,
    })
}

/// Peak growth and amplification of one mode's interval (trapezoidal rule on INTERVAL_POINTS
/// points of the mode's own growth rate, clipped at zero at the edges; the peak refined by a
/// golden-section search around the grid's best point).
fn judge(
    model: &RigModel,
    setup: &Setup,
    mode: Mode,
    from_m_s: f64,
    to_m_s: f64,
    open_ended: bool,
    judgement: &Judgement,
) -> Result<UnstableInterval, SearchError> {
    let k = mode.index();
    let root = |v: f64| modes_at(model, setup, v).map(|r| r[k]);
    let step = (to_m_s - from_m_s) / (INTERVAL_POINTS - 1) as f64;
    let mut integral = 0.0;
    let mut best = (f64::NEG_INFINITY, from_m_s);
    let mut last = 0.0_f64;
    for j in 0..INTERVAL_POINTS {
        let v = from_m_s + step * j as f64;
        let g = root(v)?.growth_per_s;
        let clipped = g.max(0.0);
        if j > 0 {
            integral += 0.5 * (clipped + last) * step;
        }
        if g > best.0 {
            best = (g, v);
        }
        last = clipped;
    }
    // Golden-section search on the bracket of the grid's best point.
    let (mut a, mut b) = ((best.1 - step).max(from_m_s), (best.1 + step).min(to_m_s));
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    while b - a > 1e-10 {
        let (c, d) = (b - ratio * (b - a), a + ratio * (b - a));
        if root(c)?.growth_per_s >= root(d)?.growth_per_s {
            b = d;
        } else {
            a = c;
        }
    }
    let peak_at_m_s = if root(0.5 * (a + b))?.growth_per_s > best.0 {
        0.5 * (a + b)
    } else {
        best.1
    };
    let peak = root(peak_at_m_s)?;
    let log_amplification = integral / judgement.acceleration_m_s2;
    let log_dwell_growth = peak.growth_per_s * judgement.dwell_s;
    let hunting =
        mode == Mode::Wheelset && (open_ended || log_amplification >= judgement.amplification.ln());
    let removing_damping_factor = match mode {
        Mode::Wheelset => None,
        Mode::Gimbal => removing_damping_factor(model, setup, from_m_s, to_m_s),
    };
    Ok(UnstableInterval {
        mode,
        e_folding_s: 1.0 / peak.growth_per_s,
        log_dwell_growth,
        dwell_growth: log_dwell_growth.exp(),
        from_m_s,
        to_m_s,
        open_ended,
        peak_growth_per_s: peak.growth_per_s,
        peak_at_m_s,
        frequency_hz: peak.frequency_hz,
        log_amplification,
        amplification: log_amplification.exp(),
        hunting,
        removing_damping_factor,
    })
}

/// The smallest factor `f >= 1` on the gimbal damping for which the gimbal's mode is stable at
/// every one of [`REMOVAL_POINTS`] speeds of `from_m_s..to_m_s`, bisected to 1e-6 relative;
/// None when even [`MAX_DAMPING_FACTOR`] leaves it unstable somewhere.
pub fn removing_damping_factor(
    model: &RigModel,
    setup: &Setup,
    from_m_s: f64,
    to_m_s: f64,
) -> Option<f64> {
    let removed = |factor: f64| {
        let mut scaled = *model;
        scaled.plant = model.plant.with_gimbal_damping_scaled(factor);
        (0..REMOVAL_POINTS).all(|j| {
            let v = from_m_s + (to_m_s - from_m_s) * j as f64 / (REMOVAL_POINTS - 1) as f64;
            roots_by_mode(&scaled, setup, v)[Mode::Gimbal.index()].growth_per_s < 0.0
        })
    };
    if !removed(MAX_DAMPING_FACTOR) {
        return None;
    }
    let (mut lo, mut hi) = (1.0, MAX_DAMPING_FACTOR);
    while hi - lo > 1e-6 * lo {
        let mid = 0.5 * (lo + hi);
        if removed(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// A coarse scan for many models: each body's growth rate from the characteristic polynomial
/// with warm-started roots, its roots sorted by mode shape ([`growth_by_mode`]), and each
/// body's unstable runs judged on their own growth, as [`hunting_boundary`] does: only the
/// wheelset's runs set the boundary (one that amplifies beyond the threshold, or is still open
/// at the top of the range); the gimbal's runs are islands. Stopped as soon as the boundary is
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
    /// The mode whose run sets the boundary: the wheelset's, where there is one.
    pub mode: Option<Mode>,
    /// Closed runs below the boundary that did not amplify enough.
    pub islands: u32,
    /// The gimbal mode's largest growth rate at the scan's points below the boundary (the
    /// whole range without one), 1/s, where it is unstable there: the gimbal-mode growth a rig
    /// held below hunting would meet.
    pub gimbal_peak_growth_below_per_s: Option<f64>,
}

/// The hunting boundary of `setup` by [`FastScan`], judged by mode. NaN growth (no spectrum)
/// counts as stable.
pub fn fast_hunting_boundary(
    model: &RigModel,
    setup: &Setup,
    scan: &FastScan,
    judgement: &Judgement,
) -> FastBoundary {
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
    // The gimbal's largest growth at the points so far, and at the points below the start of
    // the wheelset's current run (the boundary's, once that run hunts).
    let mut gimbal_peak = previous.1[Mode::Gimbal.index()];
    let mut gimbal_peak_below_run = f64::NEG_INFINITY;
    for i in 1..=points {
        let v = at(i);
        let g = growth(&mut sweep, v);
        for k in 0..2 {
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
                    if MODES[k] == Mode::Wheelset {
                        gimbal_peak_below_run = gimbal_peak;
                    }
                    runs[k] = Some((edge, 0.5 * g[k].max(0.0) * (v - edge)));
                } else if let Some((from, integral)) = runs[k].take() {
                    let integral = integral + 0.5 * previous.1[k].max(0.0) * (edge - previous.0);
                    if integral >= threshold && MODES[k] == Mode::Wheelset {
                        better(from, k, &mut best);
                    } else {
                        island_starts.push(from);
                    }
                }
            } else if let Some((_, integral)) = runs[k].as_mut() {
                *integral += 0.5 * (g[k].max(0.0) + previous.1[k].max(0.0)) * (v - previous.0);
            }
            // Only the wheelset's mode hunts: amplifying, or open at the top (a rig can run in
            // it for as long as it likes). The gimbal's runs are islands however they grow.
            if let Some((from, integral)) = runs[k]
                && MODES[k] == Mode::Wheelset
                && (integral >= threshold || i == points)
            {
                better(from, k, &mut best);
                runs[k] = None;
            }
        }
        // Known once the wheelset's mode hunts: its earlier runs have all closed.
        if best.is_some() {
            break;
        }
        gimbal_peak = gimbal_peak.max(g[Mode::Gimbal.index()]);
        previous = (v, g);
    }
    // A gimbal run still open where the scan stopped is an island too.
    island_starts.extend(runs[Mode::Gimbal.index()].map(|(from, _)| from));
    found.hunting_boundary_m_s = best.map(|b| b.0);
    found.mode = best.map(|b| b.1);
    // Islands below the boundary only (a run may close before a lower one amplifies).
    let below = found.hunting_boundary_m_s.unwrap_or(f64::INFINITY);
    found.islands = island_starts.iter().filter(|&&from| from < below).count() as u32;
    let gimbal_peak = if best.is_some() {
        gimbal_peak_below_run
    } else {
        gimbal_peak
    };
    found.gimbal_peak_growth_below_per_s = (gimbal_peak >= 0.0).then_some(gimbal_peak);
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
        // n = 7.5: the gimbal's weak growth from 2.90 m/s runs into the wheelset's hunting
        // above it; the largest real part merges them, the mode shape does not.
        let merged = Setup::passive(7.5);
        let slow = hunting_boundary(&model, &merged, &search, &judgement).unwrap();
        let fast = fast_hunting_boundary(&model, &merged, &scan, &judgement);
        let (s, f) = (
            slow.hunting_boundary_m_s.unwrap(),
            fast.hunting_boundary_m_s.unwrap(),
        );
        assert!((s - f).abs() < 1e-7 && s > 3.2, "n = 7.5: {s} vs {f}");
        assert!(slow.first_crossing_m_s.unwrap() < 2.95, "{slow:?}");
        assert_eq!(fast.mode, Some(Mode::Wheelset));
    }
}
