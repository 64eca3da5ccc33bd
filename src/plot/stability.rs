//! The stability map as the paper's Figure 3: unstable region hatched, its boundary (the zero
//! contour of the largest real part, by marching squares), and the gear-ratio line dotted.

use super::svg::{Axes, Svg};
use crate::analysis::map::StabilityMap;
use std::fmt::Write;

/// What the gear line crosses: its weak islands and its hunting boundary (from
/// [`crate::analysis::boundary`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GearLine {
    /// (from, to, amplification, e-folding time held at its peak in s, whose mode) of each
    /// island below the boundary, m/s: the wheelset's weak islands and the gimbal's growth.
    pub islands: Vec<(f64, f64, f64, f64, &'static str)>,
    pub hunting_boundary_m_s: Option<f64>,
    /// Where a rig held at constant speed sees hunting (`--definition constant-speed`).
    pub constant_speed_m_s: Option<f64>,
}

pub fn stability_map_svg(
    map: &StabilityMap,
    gear_ratio: f64,
    rolling_radius_m: f64,
    coefficients: &str,
    line: &GearLine,
) -> String {
    let (v, om) = (map.speeds_m_s, map.rotor_rad_s);
    let axes = Axes {
        x_range: (v.min, v.max),
        y_range: (om.min, om.max),
        left_px: 80.0,
        top_px: 40.0,
        width_px: 620.0,
        height_px: 460.0,
    };
    let mut svg = Svg::new(760.0, 560.0);
    svg.defs(
        r##"<pattern id="hatch" patternUnits="userSpaceOnUse" width="8" height="8" patternTransform="rotate(45)"><line x1="0" y1="0" x2="0" y2="8" stroke="#b03030" stroke-width="1.5"/></pattern>
<clipPath id="plot"><rect x="80" y="40" width="620" height="460"/></clipPath>"##,
    );

    // Hatched cells, one rect per run of unstable points along a row, each point owning the
    // half-spacing around it.
    let (dv, dom) = (
        (v.max - v.min) / (v.points - 1) as f64,
        (om.max - om.min) / (om.points - 1) as f64,
    );
    let mut cells = String::new();
    for r in 0..om.points {
        let mut c = 0;
        while c < v.points {
            if map.at(r, c) < 0.0 {
                c += 1;
                continue;
            }
            let start = c;
            while c < v.points && map.at(r, c) >= 0.0 {
                c += 1;
            }
            let x0 = axes.px((v.at(start) - dv / 2.0).max(v.min));
            let x1 = axes.px((v.at(c - 1) + dv / 2.0).min(v.max));
            let y0 = axes.py((om.at(r) + dom / 2.0).min(om.max));
            let y1 = axes.py((om.at(r) - dom / 2.0).max(om.min));
            let _ = write!(
                cells,
                r#"<rect x="{x0:.2}" y="{y0:.2}" width="{:.2}" height="{:.2}"/>"#,
                x1 - x0,
                y1 - y0
            );
        }
    }
    svg.raw(&format!(
        "<g fill=\"url(#hatch)\" stroke=\"none\">{cells}</g>\n"
    ));
    svg.raw(&format!(
        "<path d=\"{}\" fill=\"none\" stroke=\"#b03030\" stroke-width=\"1.5\" clip-path=\"url(#plot)\"/>\n",
        zero_contour(map, &axes)
    ));

    // Gear-ratio line Omega = n v / r0.
    let omega_of = |speed: f64| gear_ratio * speed / rolling_radius_m;
    svg.raw(&format!(
        "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#2040a0\" stroke-width=\"2\" stroke-dasharray=\"2 4\" clip-path=\"url(#plot)\"/>\n",
        axes.px(v.min),
        axes.py(omega_of(v.min)),
        axes.px(v.max),
        axes.py(omega_of(v.max))
    ));
    // Islands on the gear line: thick orange segments, labelled with their amplification; the
    // hunting boundary: a filled dot.
    for &(from, to, amplification, e_folding_s, mode) in &line.islands {
        let (x0, y0, x1, y1) = (
            axes.px(from),
            axes.py(omega_of(from)),
            axes.px(to),
            axes.py(omega_of(to)),
        );
        svg.raw(&format!(
            "<line class=\"island\" x1=\"{x0:.1}\" y1=\"{y0:.1}\" x2=\"{x1:.1}\" y2=\"{y1:.1}\" stroke=\"#e08000\" stroke-width=\"6\" stroke-linecap=\"round\" clip-path=\"url(#plot)\"/>\n"
        ));
        svg.text(
            x1 + 6.0,
            y1 - 6.0,
            "start",
            r##"fill="#a05000""##,
            &format!("{mode} island x{amplification:.4}; held: e-folding {e_folding_s:.0} s"),
        );
    }
    if let Some(v_c) = line.constant_speed_m_s {
        let (x, y) = (axes.px(v_c), axes.py(omega_of(v_c)));
        svg.raw(&format!(
            "<circle class=\"constant-speed\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"none\" stroke=\"#c02020\" stroke-width=\"2\" clip-path=\"url(#plot)\"/>\n"
        ));
        svg.text(
            x + 8.0,
            y - 10.0,
            "start",
            r##"fill="#c02020""##,
            &format!("constant-speed rule {v_c:.3} m/s"),
        );
    }
    if let Some(v_b) = line.hunting_boundary_m_s {
        let (x, y) = (axes.px(v_b), axes.py(omega_of(v_b)));
        svg.raw(&format!(
            "<circle class=\"hunting-boundary\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"5\" fill=\"#2040a0\" clip-path=\"url(#plot)\"/>\n"
        ));
        svg.text(
            x + 8.0,
            y + 14.0,
            "start",
            r##"fill="#2040a0""##,
            &format!("hunting boundary (wheelset mode) {v_b:.3} m/s"),
        );
    }
    svg.axes(&axes, "running speed v (m/s)", "rotor speed Omega (rad/s)");
    svg.text(
        390.0,
        24.0,
        "middle",
        "",
        &format!("Unstable region (hatched), gimbal {}, {coefficients} coefficients; dotted: Omega = {gear_ratio} v / r0", map.gimbal.name()),
    );
    svg.finish()
}

/// Path data of the zero level set, cell by cell, with linear interpolation on the edges.
fn zero_contour(map: &StabilityMap, axes: &Axes) -> String {
    let (v, om) = (map.speeds_m_s, map.rotor_rad_s);
    let mut d = String::new();
    for r in 0..om.points - 1 {
        for c in 0..v.points - 1 {
            // Corners counter-clockwise from (v_c, Omega_r).
            let corners = [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)];
            let value = |k: usize| map.at(corners[k].1, corners[k].0);
            let mut crossings = [(0.0, 0.0); 4];
            let mut n = 0;
            for k in 0..4 {
                let (a, b) = (value(k), value((k + 1) % 4));
                if (a < 0.0) != (b < 0.0) {
                    let t = a / (a - b);
                    let (ca, cb) = (corners[k], corners[(k + 1) % 4]);
                    let x = v.at(ca.0) + t * (v.at(cb.0) - v.at(ca.0));
                    let y = om.at(ca.1) + t * (om.at(cb.1) - om.at(ca.1));
                    crossings[n] = (axes.px(x), axes.py(y));
                    n += 1;
                }
            }
            for pair in crossings[..n].chunks_exact(2) {
                let _ = write!(
                    d,
                    "M{:.2} {:.2}L{:.2} {:.2}",
                    pair[0].0, pair[0].1, pair[1].0, pair[1].1
                );
            }
        }
    }
    d
}
