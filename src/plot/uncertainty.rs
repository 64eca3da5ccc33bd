//! The uncertainty study's figure: the histogram of the hunting boundary (the named speed and
//! the median marked) above the sensitivity ranking (a bar per parameter).

use super::svg::{Axes, Svg};
use crate::analysis::uncertainty::summary::Summary;
use std::fmt::Write;

pub fn uncertainty_svg(s: &Summary, setup: &str) -> String {
    let h = &s.histogram;
    let peak = h.counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let to = h.from_m_s + h.bin_width_m_s * h.counts.len() as f64;
    let x_range = (h.from_m_s.min(s.below_m_s), to.max(s.below_m_s));
    let ax = Axes {
        x_range: if x_range.1 > x_range.0 {
            x_range
        } else {
            (x_range.0 - 0.5, x_range.0 + 0.5)
        },
        y_range: (0.0, peak * 1.1),
        left_px: 80.0,
        top_px: 40.0,
        width_px: 620.0,
        height_px: 250.0,
    };
    let rows = s.sensitivity.len().max(1) as f64;
    let mut svg = Svg::new(760.0, 435.0 + 22.0 * rows);
    svg.axes(&ax, "hunting boundary [m/s]", "samples");
    let mut bars = String::new();
    for (i, &c) in h.counts.iter().enumerate() {
        let x0 = ax.px(h.from_m_s + h.bin_width_m_s * i as f64);
        let x1 = ax.px(h.from_m_s + h.bin_width_m_s * (i + 1) as f64);
        let y = ax.py(c as f64);
        let _ = write!(
            bars,
            r#"<rect x="{x0:.1}" y="{y:.1}" width="{:.1}" height="{:.1}"/>"#,
            (x1 - x0 - 1.0).max(0.5),
            ax.py(0.0) - y
        );
    }
    svg.raw(&format!(
        "<g class=\"histogram\" fill=\"#4a78b8\">{bars}</g>\n"
    ));
    let marker = |svg: &mut Svg, v: f64, colour: &str, label: &str, dy: f64| {
        let px = ax.px(v);
        svg.raw(&format!(
            r##"<line x1="{px:.1}" y1="{}" x2="{px:.1}" y2="{}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="5 3"/>
"##,
            ax.top_px,
            ax.top_px + ax.height_px
        ));
        svg.text(
            px + 4.0,
            ax.top_px + dy,
            "start",
            &format!("fill=\"{colour}\""),
            label,
        );
    };
    marker(
        &mut svg,
        s.below_m_s,
        "#b03030",
        &format!("{:.1} % below {} m/s", 100.0 * s.share_below, s.below_m_s),
        16.0,
    );
    if let Some((_, Some(median))) = s.quantiles.iter().find(|(p, _)| *p == 0.5) {
        marker(
            &mut svg,
            *median,
            "#2a6f2a",
            &format!("median {median:.3} m/s"),
            34.0,
        );
    }
    svg.text(
        390.0,
        24.0,
        "middle",
        "",
        &format!("Hunting boundary of {} samples, {setup}", s.samples),
    );
    // Sensitivity: bars from a zero line, -1..1.
    let top = 385.0;
    let (x_mid, half) = (480.0, 200.0);
    svg.text(
        80.0,
        top - 12.0,
        "start",
        "",
        "Spearman rank correlation with the boundary",
    );
    svg.raw(&format!(
        r##"<line x1="{x_mid}" y1="{}" x2="{x_mid}" y2="{}" stroke="#333"/>
"##,
        top - 4.0,
        top + 22.0 * rows
    ));
    for (i, r) in s.sensitivity.iter().enumerate() {
        let y = top + 22.0 * i as f64;
        let w = half * r.spearman.abs();
        let x = if r.spearman < 0.0 { x_mid - w } else { x_mid };
        svg.raw(&format!(
            r##"<rect x="{x:.1}" y="{y:.1}" width="{w:.1}" height="16" fill="{}"/>
"##,
            if r.spearman < 0.0 {
                "#b03030"
            } else {
                "#2a6f2a"
            }
        ));
        svg.text(270.0, y + 12.0, "end", "", &r.key);
        svg.text(
            x_mid + half + 8.0,
            y + 12.0,
            "start",
            "",
            &format!("{:+.3}", r.spearman),
        );
    }
    svg.finish()
}
