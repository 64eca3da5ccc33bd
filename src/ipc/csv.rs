//! State samples as CSV rows: `rig-probe ipc --csv` (with the wall-clock time, for latency)
//! and `--record`'s samples.csv (without it, so lockstep recordings repeat exactly). Floats
//! in Rust's shortest round-trip form: the file holds the exact bits.

use super::StateSample;
use std::fmt::Write;

const TRUE_STATE: &str = "y_m,psi_rad,xi_rad,y_dot_m_s,psi_dot_rad_s,xi_dot_rad_s";

pub fn header(wall_time: bool) -> String {
    format!(
        "sequence,sim_time_s,{}encoder_count,laser_counts,laser_y_m,flags,roller_speed_m_s,\
         roller_setpoint_m_s,roller_angle_rad,gimbal_xi_rad,rotor_rad_s,{TRUE_STATE}",
        if wall_time { "wall_time_ns," } else { "" }
    )
}

/// Appends one row and its newline to `out`.
pub fn row(out: &mut String, s: &StateSample, wall_time: bool) {
    let _ = write!(out, "{},{},", s.sequence, s.sim_time_s);
    if wall_time {
        let _ = write!(out, "{},", s.wall_time_ns);
    }
    let _ = write!(
        out,
        "{},{},{},{},{},{},{},{},{}",
        s.encoder_count,
        s.laser_counts,
        s.laser_y_m,
        s.flags,
        s.roller_speed_m_s,
        s.roller_setpoint_m_s,
        s.roller_angle_rad,
        s.gimbal_xi_rad,
        s.rotor_rad_s
    );
    for x in s.state {
        let _ = write!(out, ",{x}");
    }
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_the_header_s_columns() {
        for wall in [false, true] {
            let mut line = String::new();
            row(&mut line, &StateSample::default(), wall);
            assert_eq!(
                line.trim_end().split(',').count(),
                header(wall).split(',').count()
            );
        }
    }
}
