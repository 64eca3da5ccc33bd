//! The firmware's side of a plan: command frames encoded as the device under test would send
//! them (for `rig-probe send` and the tests). Not on the real-time path.

use super::quantity::{Binding, Received};
use super::{CanPlan, RxMessage};
use crate::can::frame::RawFrame;
use crate::rig::{Command, Rotor};

/// The quantities a command sets.
pub fn quantities(c: &Command) -> Vec<(Received, f64)> {
    match *c {
        Command::SetSpeed { speed_m_s } => vec![(Received::Speed, speed_m_s)],
        Command::Gimbal { locked, rotor } => {
            let mut v = vec![(Received::Clamp, f64::from(u8::from(locked)))];
            match rotor {
                Some(Rotor::Passive) => v.push((Received::RotorMode, 0.0)),
                Some(Rotor::Driven { rotor_rad_s }) => {
                    v.push((Received::RotorMode, 1.0));
                    v.push((Received::RotorSpeed, rotor_rad_s));
                }
                None => {}
            }
            v
        }
        Command::Kick { y_m, psi_rad } => {
            vec![(Received::KickY, y_m), (Received::KickPsi, psi_rad)]
        }
        Command::Reset => vec![(Received::Reset, f64::NAN)],
    }
}

/// Values a frame gets for bound quantities the command does not set.
fn default_of(q: Received) -> Option<f64> {
    match q {
        Received::RotorMode | Received::RotorSpeed | Received::KickY | Received::KickPsi => {
            Some(0.0)
        }
        _ => None,
    }
}

/// Parts of a command a DBC may lack (a rotor mode, a rotor speed, a yaw kick): not sent then.
fn optional(q: Received) -> bool {
    matches!(
        q,
        Received::RotorMode | Received::RotorSpeed | Received::KickPsi
    )
}

/// The frames that carry `values` (SI units), each with rolling counter `counter` and its
/// checksum. `with` gives the other quantities of the same messages; one missing is an error
/// that names it.
pub fn frames(
    plan: &CanPlan,
    values: &[(Received, f64)],
    with: &[(Received, f64)],
    counter: u64,
) -> Result<Vec<RawFrame>, String> {
    // (received message, its multiplexor page, the values it carries)
    type Group = (usize, Option<u64>, Vec<(Received, f64)>);
    let mut out: Vec<Group> = Vec::new();
    for &(q, v) in values {
        let found = plan.rx.iter().enumerate().find_map(|(i, m)| {
            m.signals
                .iter()
                .find(|s| s.quantity == q)
                .map(|s| (i, s.page))
        });
        let Some((i, page)) = found else {
            if optional(q) {
                continue;
            }
            return Err(format!(
                "the mapping binds no signal to `{}`",
                Binding::Received(q).name()
            ));
        };
        match out
            .iter_mut()
            .find(|(j, p, _)| *j == i && (p.is_none() || page.is_none() || *p == page))
        {
            Some(entry) => {
                entry.1 = entry.1.or(page);
                entry.2.push((q, v));
            }
            None => out.push((i, page, vec![(q, v)])),
        }
    }
    out.into_iter()
        .map(|(i, page, vals)| encode(&plan.rx[i], page, &vals, with, counter))
        .collect()
}

fn encode(
    m: &RxMessage,
    page: Option<u64>,
    values: &[(Received, f64)],
    with: &[(Received, f64)],
    counter: u64,
) -> Result<RawFrame, String> {
    let id = &m.identity;
    let mut f = RawFrame {
        id: id.id,
        extended: id.extended,
        fd: id.fd,
        len: id.len,
        ..RawFrame::default()
    };
    let page = page.or_else(|| m.mux.as_ref().map(|x| x.pages[0]));
    if let (Some(x), Some(p)) = (&m.mux, page) {
        x.codec.put_raw_bits(&mut f.data, p);
    }
    for s in &m.signals {
        if s.page.is_some() && s.page != page {
            continue;
        }
        let given = values
            .iter()
            .chain(with)
            .find(|(q, _)| *q == s.quantity)
            .map(|x| x.1);
        let si = match given.or_else(|| default_of(s.quantity)) {
            Some(v) => v,
            None => {
                return Err(format!(
                    "{}.{} also carries `{}`: give its value (rig-probe send --with {}=VALUE)",
                    id.name,
                    s.name,
                    Binding::Received(s.quantity).name(),
                    Binding::Received(s.quantity).name()
                ));
            }
        };
        let raw_value = match (s.quantity, s.equals, s.modes) {
            (Received::Reset, Some(e), _) => e,
            (Received::Reset, None, _) => 1.0,
            (Received::RotorMode, _, Some((passive, driven))) => {
                if si == 0.0 {
                    passive
                } else {
                    driven
                }
            }
            _ => si * s.scale,
        };
        if s.codec.encode(&mut f.data, raw_value) {
            return Err(format!(
                "{}.{}: {raw_value} lies outside the signal's range",
                id.name, s.name
            ));
        }
    }
    if let Some(c) = &m.counter {
        c.put_raw_bits(&mut f.data, counter);
    }
    if let Some(c) = m.checksum {
        f.data[c.byte] = c.of(f.payload());
    }
    if let Some(checker) = &m.e2e {
        let len = usize::from(f.len);
        let counter = (counter % u64::from(checker.profile.counter_modulus())) as u16;
        checker.profile.protect(&mut f.data[..len], counter);
    }
    Ok(f)
}
