//! A fitted recording's figure: the measured laser reading and the model's at the optimum,
//! against time (min/max per pixel column, so a long recording stays a small file).

use super::svg::{Axes, Svg};
use std::fmt::Write;

/// Columns of the plot area; each holds the min and max of the samples that fall in it.
const COLUMNS: usize = 700;

fn envelope(t: &[f64], v: &[f64], ax: &Axes) -> String {
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let mut cols: Vec<Option<(f64, f64)>> = vec![None; COLUMNS];
    for (&ti, &vi) in t.iter().zip(v) {
        let c = (((ti - t0) / (t1 - t0).max(1e-12)) * (COLUMNS - 1) as f64) as usize;
        let e = cols[c.min(COLUMNS - 1)].get_or_insert((vi, vi));
        e.0 = e.0.min(vi);
        e.1 = e.1.max(vi);
    }
    let mut d = String::new();
    for (c, e) in cols.iter().enumerate() {
        if let Some((lo, hi)) = e {
            let x = ax.left_px + ax.width_px * c as f64 / (COLUMNS - 1) as f64;
            let _ = write!(
                d,
                "{}{x:.1},{:.1}L{x:.1},{:.1}",
                if d.is_empty() { "M" } else { "L" },
                ax.py(*lo),
                ax.py(*hi)
            );
        }
    }
    d
}

/// `measured_m` and `fitted_m` (laser readings, m) at `time_s`.
pub fn identify_svg(
    name: &str,
    time_s: &[f64],
    measured_m: &[f64],
    fitted_m: &[f64],
    rms_m: f64,
) -> String {
    let mm = |v: &[f64]| v.iter().map(|x| x * 1e3).collect::<Vec<_>>();
    let (meas, fit) = (mm(measured_m), mm(fitted_m));
    let lo = meas
        .iter()
        .chain(&fit)
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let hi = meas
        .iter()
        .chain(&fit)
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = ((hi - lo) * 0.05).max(1e-6);
    let ax = Axes {
        x_range: (time_s[0], time_s[time_s.len() - 1].max(time_s[0] + 1e-9)),
        y_range: (lo - pad, hi + pad),
        left_px: 80.0,
        top_px: 40.0,
        width_px: 640.0,
        height_px: 300.0,
    };
    let mut svg = Svg::new(760.0, 400.0);
    svg.axes(&ax, "time [s]", "laser y [mm]");
    svg.raw(&format!(
        "<path class=\"measured\" d=\"{}\" fill=\"none\" stroke=\"#9a9a9a\" stroke-width=\"1\"/>\n",
        envelope(time_s, &meas, &ax)
    ));
    svg.raw(&format!(
        "<path class=\"fitted\" d=\"{}\" fill=\"none\" stroke=\"#c0392b\" stroke-width=\"1.2\"/>\n",
        envelope(time_s, &fit, &ax)
    ));
    svg.text(
        ax.left_px,
        24.0,
        "start",
        "",
        &format!(
            "{name}: measured (grey) and fitted (red); residual RMS {:.2} um",
            rms_m * 1e6
        ),
    );
    svg.finish()
}
