//! The limit-cycle figures: the bifurcation diagram (amplitude against speed, two starts and
//! the ramp-down, the linear critical speed marked) and the Campbell diagram (frequency
//! against speed, marker area after amplitude, Klingel line and eigenvalue frequency).

use super::svg::{Axes, Svg};
use crate::analysis::continuation::Continuation;
use crate::analysis::limit_cycle::{RampPoint, Settled};
use std::fmt::Write;

fn axes(x: (f64, f64), y: (f64, f64)) -> Axes {
    Axes {
        x_range: x,
        y_range: y,
        left_px: 80.0,
        top_px: 40.0,
        width_px: 620.0,
        height_px: 420.0,
    }
}

fn vertical_marker(svg: &mut Svg, ax: &Axes, x: f64, label: &str) {
    if !(ax.x_range.0..=ax.x_range.1).contains(&x) {
        return;
    }
    let px = ax.px(x);
    svg.raw(&format!(
        r##"<line x1="{px:.1}" y1="{}" x2="{px:.1}" y2="{}" stroke="#555" stroke-dasharray="6 4"/>
"##,
        ax.top_px,
        ax.top_px + ax.height_px
    ));
    svg.text(
        px + 4.0,
        ax.top_px + 16.0,
        "start",
        r##"fill="#555""##,
        label,
    );
}

fn polyline(points: impl Iterator<Item = (f64, f64)>, ax: &Axes, style: &str) -> String {
    let mut d = String::new();
    for (x, y) in points {
        let _ = write!(d, "{:.1},{:.1} ", ax.px(x), ax.py(y));
    }
    format!("<polyline points=\"{d}\" fill=\"none\" {style}/>\n")
}

fn legend(svg: &mut Svg, entries: &[(&str, &str)]) {
    for (i, (swatch, label)) in entries.iter().enumerate() {
        let y = 62.0 + 18.0 * i as f64;
        svg.raw(&swatch.replace("{Y}", &format!("{y:.1}")));
        svg.text(118.0, y + 4.0, "start", "", label);
    }
}

pub fn bifurcation_svg(
    points: &[(f64, Settled, Settled)],
    ramp: &[RampPoint],
    linear_critical_m_s: Option<f64>,
    clearance_m: f64,
    continuation: &Continuation,
) -> String {
    let v_min = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let v_max = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let a_max = points
        .iter()
        .flat_map(|(_, r, l)| [r.amplitude_m, l.amplitude_m])
        .chain(ramp.iter().map(|r| r.amplitude_m))
        .fold(clearance_m, f64::max)
        * 1e3
        * 1.1;
    let ax = axes((v_min, v_max), (0.0, a_max));
    let mut svg = Svg::new(760.0, 520.0);
    svg.axes(
        &ax,
        "running speed v [m/s]",
        "hunting amplitude max |y| [mm]",
    );
    let clearance_px = ax.py(clearance_m * 1e3);
    svg.raw(&format!(
        r##"<line x1="{}" y1="{clearance_px:.1}" x2="{}" y2="{clearance_px:.1}" stroke="#999" stroke-dasharray="2 3"/>
"##,
        ax.left_px,
        ax.left_px + ax.width_px
    ));
    svg.text(
        ax.left_px + ax.width_px - 4.0,
        clearance_px - 5.0,
        "end",
        r##"fill="#777""##,
        "flange clearance",
    );
    if let Some(v) = linear_critical_m_s {
        vertical_marker(&mut svg, &ax, v, &format!("linear v_c = {v:.3} m/s"));
    }
    svg.raw(&polyline(
        ramp.iter().map(|r| (r.speed_m_s, r.amplitude_m * 1e3)),
        &ax,
        r##"stroke="#2a6f2a" stroke-width="1.5""##,
    ));
    for (v, rest, large) in points {
        let (x, yr, yl) = (
            ax.px(*v),
            ax.py(rest.amplitude_m * 1e3),
            ax.py(large.amplitude_m * 1e3),
        );
        svg.raw(&format!(
            r##"<circle cx="{x:.1}" cy="{yl:.1}" r="6" fill="none" stroke="#b03030" stroke-width="1.5"/>
<circle cx="{x:.1}" cy="{yr:.1}" r="3" fill="#1f4f99"/>
"##
        ));
    }
    legend(
        &mut svg,
        &[
            (
                r##"<circle cx="104" cy="{Y}" r="3" fill="#1f4f99"/>"##,
                "started near rest",
            ),
            (
                r##"<circle cx="104" cy="{Y}" r="6" fill="none" stroke="#b03030" stroke-width="1.5"/>"##,
                "started on a large cycle",
            ),
            (
                r##"<line x1="94" y1="{Y}" x2="114" y2="{Y}" stroke="#2a6f2a" stroke-width="1.5"/>"##,
                "slow ramp-down",
            ),
            (
                r##"<line x1="94" y1="{Y}" x2="114" y2="{Y}" stroke="#d07000" stroke-width="2"/>"##,
                "continuation down (inset)",
            ),
            (
                r##"<line x1="94" y1="{Y}" x2="114" y2="{Y}" stroke="#7030a0" stroke-width="2"/>"##,
                "continuation up from rest (inset)",
            ),
        ],
    );
    continuation_inset(&mut svg, continuation, linear_critical_m_s);
    svg.finish()
}

/// The continuation near onset, magnified: both branches and the window where the cycle and
/// stable rest coexist (shaded).
fn continuation_inset(svg: &mut Svg, c: &Continuation, linear_critical_m_s: Option<f64>) {
    let all = || c.down.iter().chain(&c.up);
    let lowest = all().map(|p| p.speed_m_s).fold(f64::INFINITY, f64::min);
    let highest = all().map(|p| p.speed_m_s).fold(f64::NEG_INFINITY, f64::max);
    if lowest.partial_cmp(&highest) != Some(std::cmp::Ordering::Less) {
        return;
    }
    let a_max = all().map(|p| p.amplitude_m).fold(0.0, f64::max) * 1e3 * 1.15;
    let ax = Axes {
        x_range: (lowest, highest),
        y_range: (0.0, a_max.max(1e-3)),
        left_px: 450.0,
        top_px: 250.0,
        width_px: 230.0,
        height_px: 130.0,
    };
    svg.raw(&format!(
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#fff" stroke="#888"/>
"##,
        ax.left_px - 40.0,
        ax.top_px - 24.0,
        ax.width_px + 52.0,
        ax.height_px + 66.0
    ));
    if let (Some(fold), Some(onset)) = (c.fold_m_s, c.onset_m_s) {
        let (x0, x1) = (ax.px(fold), ax.px(onset));
        svg.raw(&format!(
            r##"<rect class="window" x="{x0:.1}" y="{}" width="{:.1}" height="{}" fill="#f3d9a0"/>
"##,
            ax.top_px,
            (x1 - x0).max(1.0),
            ax.height_px
        ));
    }
    svg.axes(&ax, "v [m/s]", "[mm]");
    if let Some(v) = linear_critical_m_s {
        vertical_marker(svg, &ax, v, "v_c");
    }
    svg.raw(&polyline(
        c.down.iter().map(|p| (p.speed_m_s, p.amplitude_m * 1e3)),
        &ax,
        r##"class="down" stroke="#d07000" stroke-width="2""##,
    ));
    svg.raw(&polyline(
        c.up.iter().map(|p| (p.speed_m_s, p.amplitude_m * 1e3)),
        &ax,
        r##"class="up" stroke="#7030a0" stroke-width="2""##,
    ));
    let label = match c.window_m_s {
        Some(w) => format!("window {:.4} m/s (shaded)", w),
        None => "no window found".into(),
    };
    svg.text(ax.left_px, ax.top_px - 8.0, "start", "", &label);
}

/// `(v, frequency, amplitude, klingel, eigen)` per speed.
pub fn campbell_svg(
    points: &[(f64, Option<f64>, f64, f64, f64)],
    linear_critical_m_s: Option<f64>,
) -> String {
    let v_min = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let v_max = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let f_max = points
        .iter()
        .flat_map(|p| [p.1.unwrap_or(0.0), p.3, p.4])
        .fold(0.0, f64::max)
        * 1.15;
    let a_max = points.iter().map(|p| p.2).fold(1e-12, f64::max);
    let ax = axes((v_min, v_max), (0.0, f_max));
    let mut svg = Svg::new(760.0, 520.0);
    svg.axes(&ax, "running speed v [m/s]", "hunting frequency [Hz]");
    if let Some(v) = linear_critical_m_s {
        vertical_marker(&mut svg, &ax, v, &format!("linear v_c = {v:.3} m/s"));
    }
    svg.raw(&polyline(
        points.iter().map(|p| (p.0, p.3)),
        &ax,
        r##"stroke="#555" stroke-dasharray="6 4""##,
    ));
    svg.raw(&polyline(
        points.iter().map(|p| (p.0, p.4)),
        &ax,
        r##"stroke="#2a6f2a" stroke-width="1.5""##,
    ));
    for &(v, f, a, _, _) in points {
        if let Some(f) = f {
            // Marker area proportional to amplitude.
            let r = 2.0 + 10.0 * (a / a_max).sqrt();
            svg.raw(&format!(
                r##"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="#b03030" fill-opacity="0.45" stroke="#b03030"/>
"##,
                ax.px(v),
                ax.py(f)
            ));
        }
    }
    legend(
        &mut svg,
        &[
            (
                r##"<circle cx="104" cy="{Y}" r="6" fill="#b03030" fill-opacity="0.45" stroke="#b03030"/>"##,
                "simulated hunting (area ~ amplitude)",
            ),
            (
                r##"<line x1="94" y1="{Y}" x2="114" y2="{Y}" stroke="#555" stroke-dasharray="6 4"/>"##,
                "Klingel v / S1",
            ),
            (
                r##"<line x1="94" y1="{Y}" x2="114" y2="{Y}" stroke="#2a6f2a" stroke-width="1.5"/>"##,
                "eigenvalue frequency (linear)",
            ),
        ],
    );
    svg.finish()
}
