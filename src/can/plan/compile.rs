//! DBC + mapping -> [`CanPlan`], with every warning and error `rig-sim can check` reports.

use super::mapping::{CycleOption, Equals, Mapping, MessageEntry};
use super::quantity::{Binding, Sent};
use super::rx::{RxMessage, RxSignal};
use super::tx::{TxMessage, TxSignal};
use super::{CanPlan, ChecksumSlot, Cycle, Identity, Mux, options, units};
use crate::can::frame::{MAX_DATA, valid_length};
use crate::can::name::Name;
use crate::can::signal::SignalCodec;
use can_dbc::{
    AttributeDefinition, AttributeValue, AttributeValueType, Dbc, Message, MessageId,
    MultiplexIndicator, Signal,
};
use std::collections::BTreeMap;

/// What the plan needs from the rest of the configuration.
#[derive(Clone, Debug)]
pub struct Context {
    pub rate_hz: f64,
    pub max_speed_m_s: f64,
    pub laser_range_m: f64,
    pub laser_resolution_m: f64,
    /// Cycles for sent messages the mapping gives none (the default DBC's four frames, from
    /// `can.*-rate-hz`): the config key and its rate, Hz (rounded to whole ticks, as ever).
    pub fallback_rates: BTreeMap<String, (&'static str, f64)>,
    /// The fastest rotor the rig can turn, rad/s (the passive rotor at the top speed).
    pub max_rotor_rad_s: f64,
    /// The angle resolution a gimbal or yaw signal should have (`gimbal-sensor.resolution-rad`).
    pub angle_resolution_rad: f64,
    /// Listen to this (id, mask) block of standard IDs instead of the mapped IDs alone.
    pub listen_block: Option<(u32, u32)>,
}

/// One bound signal as the plan reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalLine {
    pub signal: String,
    pub binding: String,
    pub page: Option<u64>,
    pub bits: String,
    /// "raw * factor + offset unit", and the conversion from the quantity's SI unit.
    pub scale: String,
    pub conversion: String,
}

/// One mapped message as the plan reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct MessageLine {
    pub name: String,
    pub id: u32,
    pub extended: bool,
    pub fd: bool,
    pub send: bool,
    pub dlc: u8,
    /// Frames per second (None: not cyclic, not counted in the bus load).
    pub rate_hz: Option<f64>,
    pub cycle: String,
    pub signals: Vec<SignalLine>,
    /// Protection and supervision, in words (`E2E Profile 1 ...`, `supervised: ...`).
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, Default)]
pub struct Compiled {
    pub plan: CanPlan,
    pub messages: Vec<MessageLine>,
    pub warnings: Vec<String>,
    pub errors: Vec<String>,
}

/// Whether a message is CAN FD, from its `VFrameFormat`: an ENUM attribute whose index is
/// resolved through the DBC's own `BA_DEF_ BO_ "VFrameFormat" ENUM ...` list, as cantools
/// does (CANdb++ puts StandardCAN_FD at 14, other editors at 2); without the attribute, a
/// payload above 8 bytes is FD.
fn frame_format(dbc: &Dbc, m: &Message) -> Result<bool, String> {
    let Some(v) = dbc.resolved_message_attribute(m.id, "VFrameFormat") else {
        return Ok(m.size > 8);
    };
    let text = enum_text(dbc, "VFrameFormat", v)?;
    match text.as_str() {
        "StandardCAN_FD" | "ExtendedCAN_FD" => Ok(true),
        "StandardCAN" | "ExtendedCAN" | "J1939PG" => Ok(false),
        other => Err(format!(
            "VFrameFormat \"{other}\": not a frame format rig-sim sends (StandardCAN, ExtendedCAN, J1939PG, StandardCAN_FD, ExtendedCAN_FD)"
        )),
    }
}

/// An ENUM attribute's value as the text of its definition's list (a string value as is).
pub fn enum_text(dbc: &Dbc, name: &str, v: &AttributeValue) -> Result<String, String> {
    let list = dbc.attribute_definitions.iter().find_map(|d| match d {
        AttributeDefinition::Message(n, AttributeValueType::Enum(list))
        | AttributeDefinition::Signal(n, AttributeValueType::Enum(list))
        | AttributeDefinition::Node(n, AttributeValueType::Enum(list))
        | AttributeDefinition::Plain(n, AttributeValueType::Enum(list))
            if n == name =>
        {
            Some(list)
        }
        _ => None,
    });
    let index = match v {
        AttributeValue::String(s) => return Ok(s.clone()),
        AttributeValue::Uint(u) => *u,
        AttributeValue::Int(i) if *i >= 0 => *i as u64,
        other => return Err(format!("{name} = {other:?}: not an index of its ENUM")),
    };
    let Some(list) = list else {
        return Err(format!(
            "{name} = {index}, but the DBC defines no ENUM for it (BA_DEF_ BO_ \"{name}\" ENUM ...): the index cannot be resolved"
        ));
    };
    list.get(index as usize).cloned().ok_or_else(|| {
        format!(
            "{name} = {index}: its ENUM has {} values (0 to {})",
            list.len(),
            list.len().saturating_sub(1)
        )
    })
}

/// A start value's raw bits: an integer the raw type holds, or the IEEE value itself.
fn start_raw(c: &SignalCodec, v: &AttributeValue) -> Result<u64, String> {
    use crate::can::signal::Raw;
    let exact = |v: &AttributeValue| -> Option<i128> {
        match *v {
            AttributeValue::Uint(u) => Some(i128::from(u)),
            AttributeValue::Int(i) => Some(i128::from(i)),
            AttributeValue::Double(d) if d.fract() == 0.0 && d.abs() < 1.8e19 => Some(d as i128),
            _ => None,
        }
    };
    match c.raw {
        Raw::Float | Raw::Double => {
            let x = number(v).ok_or_else(|| format!("{v:?} is not a number"))?;
            Ok(match c.raw {
                Raw::Float => u64::from((x as f32).to_bits()),
                _ => x.to_bits(),
            })
        }
        Raw::Unsigned | Raw::Signed => {
            let (lo, hi) = c.raw_integer_limits();
            match exact(v) {
                Some(r) if (lo..=hi).contains(&r) => {
                    Ok(r as u64 & crate::can::bits::low_mask(c.bits))
                }
                Some(r) => Err(format!(
                    "{r} does not fit the signal's {} raw integer ({lo} to {hi})",
                    if c.raw == Raw::Signed {
                        "signed"
                    } else {
                        "unsigned"
                    }
                )),
                None => Err(format!("{v:?} is not an integer raw value")),
            }
        }
    }
}

/// Plain multiplexing only: one switch (`M`), each multiplexed signal on one page (`m<n>`);
/// a nested switch (`m<n>M`) or an SG_MUL_VAL_ beyond that (ranges, another switch) is
/// refused rather than mapped wrong.
fn simple_multiplexing(dbc: &Dbc, m: &Message) -> Result<(), String> {
    let switches: Vec<&Signal> = m
        .signals
        .iter()
        .filter(|s| s.multiplexer_indicator == MultiplexIndicator::Multiplexor)
        .collect();
    if let Some(s) = m.signals.iter().find(|s| {
        matches!(
            s.multiplexer_indicator,
            MultiplexIndicator::MultiplexorAndMultiplexedSignal(_)
        )
    }) {
        return Err(format!(
            "{} is a nested multiplexor switch (m<n>M, extended multiplexing): not supported; rig-sim maps one switch with one value per page",
            s.name
        ));
    }
    if switches.len() > 1 {
        return Err(format!(
            "{} multiplexor switches ({}): not supported; rig-sim maps one switch",
            switches.len(),
            switches
                .iter()
                .map(|s| s.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    for x in dbc
        .extended_multiplex
        .iter()
        .filter(|x| x.message_id == m.id)
    {
        let signal = m.signals.iter().find(|s| s.name == x.signal_name);
        let page = signal.and_then(page_of);
        let plain = switches
            .first()
            .is_some_and(|s| s.name == x.multiplexor_signal_name)
            && x.mappings.len() == 1
            && x.mappings[0].min_value == x.mappings[0].max_value
            && page == Some(x.mappings[0].min_value);
        if !plain {
            let ranges: Vec<String> = x
                .mappings
                .iter()
                .map(|r| format!("{}-{}", r.min_value, r.max_value))
                .collect();
            return Err(format!(
                "SG_MUL_VAL_ {} {} {}: extended multiplexing (a signal on a range of pages or under another switch) is not supported; rig-sim maps one switch with one value per page",
                x.signal_name,
                x.multiplexor_signal_name,
                ranges.join(", ")
            ));
        }
    }
    Ok(())
}

fn number(v: &AttributeValue) -> Option<f64> {
    match v {
        AttributeValue::Uint(u) => Some(*u as f64),
        AttributeValue::Int(i) => Some(*i as f64),
        AttributeValue::Double(d) => Some(*d),
        AttributeValue::String(_) => None,
    }
}

/// The multiplexor page a signal belongs to (None: plain, or the switch itself).
pub fn page_of(s: &Signal) -> Option<u64> {
    match s.multiplexer_indicator {
        MultiplexIndicator::MultiplexedSignal(p)
        | MultiplexIndicator::MultiplexorAndMultiplexedSignal(p) => Some(p),
        _ => None,
    }
}

fn identity(m: &Message, fd: bool) -> Identity {
    let (id, extended) = match m.id {
        MessageId::Standard(id) => (u32::from(id), false),
        MessageId::Extended(id) => (id, true),
    };
    Identity {
        name: m.name.clone(),
        key: Name::frame(&m.name),
        id,
        extended,
        fd,
        len: m.size.min(MAX_DATA as u64) as u8,
    }
}

fn bits_text(s: &Signal) -> String {
    format!(
        "{}|{}@{}{}",
        s.start_bit,
        s.size,
        if s.byte_order == can_dbc::ByteOrder::LittleEndian {
            1
        } else {
            0
        },
        if s.value_type == can_dbc::ValueType::Signed {
            '-'
        } else {
            '+'
        }
    )
}

struct Builder<'a> {
    dbc: &'a Dbc,
    origin: &'a str,
    ctx: &'a Context,
    out: Compiled,
    bound_commands: BTreeMap<&'static str, String>,
}

/// Compiles `mapping` against `dbc` (`origin` names the DBC in messages).
pub fn compile(dbc: &Dbc, origin: &str, mapping: &Mapping, ctx: &Context) -> Compiled {
    let mut b = Builder {
        dbc,
        origin,
        ctx,
        out: Compiled::default(),
        bound_commands: BTreeMap::new(),
    };
    b.out.plan.dbc = origin.to_owned();
    // In the DBC's order, so frames due in one tick leave in the file's order.
    for m in &dbc.messages {
        if let Some(e) = mapping.send.get(&m.name) {
            b.message(m, e, true);
        }
        if let Some(e) = mapping.receive.get(&m.name) {
            b.message(m, e, false);
        }
    }
    for (dir, side) in [("send", &mapping.send), ("receive", &mapping.receive)] {
        for name in side.keys() {
            if !dbc.messages.iter().any(|m| &m.name == name) {
                b.out
                    .errors
                    .push(format!("[{dir}.{name}]: no message {name} in {origin}"));
            }
        }
    }
    b.duplicates();
    b.reactions(&mapping.reactions);
    if b.out.plan.tx.is_empty() && b.out.plan.rx.is_empty() {
        b.out
            .warnings
            .push("the mapping binds no message: the daemon sends and accepts no frame".into());
    }
    b.filters();
    b.out
}

impl Builder<'_> {
    fn error(&mut self, e: String) {
        self.out.errors.push(e);
    }

    fn message(&mut self, m: &Message, e: &MessageEntry, send: bool) {
        let dir = if send { "send" } else { "receive" };
        let here = format!("{}.{}", dir, m.name);
        let fd = match frame_format(self.dbc, m) {
            Ok(fd) => fd,
            Err(err) => {
                self.error(format!("[{here}]: {err}"));
                return;
            }
        };
        if let MessageId::Standard(raw) = m.id
            && raw > 0x7FF
        {
            self.error(format!(
                "[{here}]: ID {raw} (0x{raw:X}) is above 0x7FF, the largest standard ID; a 29-bit ID carries the extended flag, bit 31 ({})",
                u32::from(raw) | 0x8000_0000
            ));
            return;
        }
        if !valid_length(m.size as usize, fd) || m.size as usize > MAX_DATA {
            self.error(format!(
                "[{here}]: {} bytes is not a {} frame length",
                m.size,
                if fd { "CAN FD" } else { "classic CAN (0-8)" }
            ));
            return;
        }
        let id = identity(m, fd);
        let payload = id.len as usize;
        let mut template = [0u8; MAX_DATA];
        let mut codecs: Vec<(&Signal, SignalCodec)> = Vec::new();
        for s in &m.signals {
            let ext = self
                .dbc
                .extended_value_type_for_signal(m.id, &s.name)
                .copied();
            match SignalCodec::compile(s, ext, payload) {
                Ok(c) => {
                    // Unbound signals go out at their start value (GenSigStartValue, the raw
                    // value: an integer, or for an IEEE signal the float itself, as cantools).
                    let start =
                        self.dbc
                            .resolved_signal_attribute(m.id, &s.name, "GenSigStartValue");
                    // Only a sent message goes out from its template.
                    match start.filter(|_| send).map(|v| start_raw(&c, v)).transpose() {
                        Ok(raw) => c.put_raw_bits(&mut template, raw.unwrap_or(0)),
                        Err(err) => {
                            self.error(format!("{}.{}: GenSigStartValue {err}", m.name, s.name))
                        }
                    }
                    codecs.push((s, c));
                }
                Err(err) => {
                    if e.signals.contains_key(&s.name) {
                        self.error(format!("{}.{}: {err}", m.name, s.name));
                    }
                }
            }
        }
        self.overlaps(m, &codecs, &here);
        for name in e.signals.keys() {
            if !m.signals.iter().any(|s| &s.name == name) {
                self.error(format!(
                    "[{here}] {name}: no signal {name} in message {} of {}",
                    m.name, self.origin
                ));
            }
        }
        if let Err(err) = simple_multiplexing(self.dbc, m) {
            self.error(format!("[{here}]: {err}"));
            return;
        }
        let mux_signal = codecs
            .iter()
            .find(|(s, _)| s.multiplexer_indicator == MultiplexIndicator::Multiplexor)
            .map(|(s, c)| ((*s).clone(), *c));
        // Whether a frame carrying signal `s` carries a command besides the reset (a signal of
        // the same multiplexor page, or unmultiplexed): then a reset key of 0 is "no action"
        // rather than a rejected frame.
        let other_commands = |s: &Signal| {
            e.signals.iter().any(|(name, entry)| {
                let command = matches!(
                    Binding::parse(&entry.quantity),
                    Some(Binding::Received(q)) if q != super::quantity::Received::Reset
                );
                let page = m.signals.iter().find(|x| &x.name == name).and_then(page_of);
                command && (page.is_none() || page_of(s).is_none() || page == page_of(s))
            })
        };
        // The E2E header's bits: the DBC's own CRC and counter signals there need no binding.
        let e2e_parsed = super::options::e2e(&e.options);
        let e2e_header: Vec<i64> = match &e2e_parsed {
            Ok(Some((p, _))) => super::options::header_bits(p),
            _ => Vec::new(),
        };
        let mut counter = None;
        let mut checksum = None;
        let mut tx_signals = Vec::new();
        let mut rx_signals = Vec::new();
        let mut lines = Vec::new();
        for (s, codec) in &codecs {
            let Some(entry) = e.signals.get(&s.name) else {
                let is_mux = mux_signal.as_ref().is_some_and(|(x, _)| x.name == s.name);
                let in_header = codec.positions().iter().all(|b| e2e_header.contains(b));
                if send && !is_mux && !in_header {
                    self.out.warnings.push(format!(
                        "{}.{}: not bound; sent as its DBC start value",
                        m.name, s.name
                    ));
                }
                continue;
            };
            let at = format!("{}.{}", m.name, s.name);
            if mux_signal.as_ref().is_some_and(|(x, _)| x.name == s.name) {
                self.error(format!(
                    "{at}: {} is the message's multiplexor switch: the plan writes the page number there (choose the pages with mux-pages), it cannot carry `{}`",
                    s.name, entry.quantity
                ));
                continue;
            }
            let Some(binding) = Binding::parse(&entry.quantity) else {
                self.error(format!(
                    "{at}: unknown quantity `{}` (one of {})",
                    entry.quantity,
                    Binding::all_names()
                ));
                continue;
            };
            let page = page_of(s);
            let mut conversion = String::new();
            let scale = match binding {
                Binding::Counter => {
                    if codec.raw != crate::can::signal::Raw::Unsigned || codec.bits > 32 {
                        self.error(format!(
                            "{at}: a counter is an unsigned integer of 1 to 32 bits"
                        ));
                    }
                    counter = Some(*codec);
                    conversion.push_str(&format!(
                        "rolling, wraps at {}",
                        1_u64 << codec.bits.min(32)
                    ));
                    1.0
                }
                Binding::Checksum(kind) => {
                    let positions = codec.positions();
                    let byte = positions[0] / 8;
                    if codec.bits != 8 || positions.iter().any(|p| p / 8 != byte) {
                        self.error(format!(
                            "{at}: a checksum fills one whole byte (8 bits, byte-aligned)"
                        ));
                    }
                    checksum = Some(ChecksumSlot {
                        kind,
                        byte: byte as usize,
                        data_id: None,
                    });
                    conversion.push_str(&format!("{} over the other bytes", kind.name()));
                    1.0
                }
                Binding::Sent(_) if !send => {
                    self.error(format!("{at}: `{}` is sent, not received", entry.quantity));
                    continue;
                }
                Binding::Received(_) if send => {
                    self.error(format!(
                        "{at}: `{}` is a command, received, not sent",
                        entry.quantity
                    ));
                    continue;
                }
                _ => {
                    let dim = binding.dimension();
                    match (entry.factor, units::scale(dim, &s.unit)) {
                        (Some(f), _) if !(f.is_finite() && f != 0.0) => {
                            self.error(format!("{at}: factor {f} must be finite and not 0"));
                            continue;
                        }
                        (Some(f), _) => {
                            conversion = format!("{} = {f} x {}", label(&s.unit), dim.si());
                            f
                        }
                        (None, Ok(k)) => {
                            conversion = if dim == units::Dimension::None {
                                "as is".into()
                            } else {
                                format!("{} = {} x {}", label(&s.unit), short(k), dim.si())
                            };
                            k
                        }
                        (None, Err(err)) => {
                            self.error(format!("{at}: {err}"));
                            continue;
                        }
                    }
                }
            };
            let table = self.dbc.value_descriptions_for_signal(m.id, &s.name);
            let value_of = |key: &str, v: &Option<Equals>| -> Result<Option<f64>, String> {
                match v {
                    None => Ok(None),
                    Some(Equals::Number(v)) => Ok(Some(*v)),
                    Some(Equals::Name(n)) => table
                        .and_then(|t| t.iter().find(|d| &d.description == n))
                        .map(|d| Some(d.id as f64))
                        .ok_or_else(|| {
                            format!("{at}: {key} = \"{n}\": no such value in the signal's value table (VAL_)")
                        }),
                }
            };
            let (equals, idle) = match (
                value_of("equals", &entry.equals),
                value_of("idle", &entry.idle),
            ) {
                (Ok(e), Ok(i)) => (e, i),
                (Err(err), _) | (_, Err(err)) => {
                    self.error(err);
                    continue;
                }
            };
            // "No action": a reset key's 0 by default in a message that carries other commands
            // too, so one frame can kick (or set a speed) without resetting.
            let idle = idle.or(match binding {
                Binding::Received(super::quantity::Received::Reset) if other_commands(s) => {
                    Some(0.0)
                }
                _ => None,
            });
            if let Some(e) = equals {
                let holds = codec.in_range(e)
                    && codec.representable().is_none_or(|(lo, hi)| {
                        e >= lo - 0.5 * codec.factor.abs() && e <= hi + 0.5 * codec.factor.abs()
                    });
                if !holds {
                    self.out.warnings.push(format!(
                        "{at}: equals = {} can never be received (outside what the signal holds): the command never acts",
                        short(e)
                    ));
                }
                if idle == Some(e) {
                    self.out.warnings.push(format!(
                        "{at}: equals and idle are both {}: the command never acts",
                        short(e)
                    ));
                }
            }
            // A mode signal with a value table naming "passive" and "driven" uses its values.
            let modes = match binding {
                Binding::Received(super::quantity::Received::RotorMode)
                | Binding::Sent(Sent::RotorDriven) => table.and_then(|t| {
                    let find = |name: &str| {
                        t.iter()
                            .find(|d| d.description.eq_ignore_ascii_case(name))
                            .map(|d| d.id as f64)
                    };
                    Some((find("passive")?, find("driven")?))
                }),
                _ => None,
            };
            if let Some((p, d)) = modes {
                conversion = format!(
                    "passive = {}, driven = {} (value table)",
                    short(p),
                    short(d)
                );
            }
            if let Binding::Received(r) = binding {
                let name = binding.name();
                if let Some(first) = self.bound_commands.insert(name, at.clone()) {
                    self.error(format!("{at}: `{name}` is bound twice (also {first})"));
                }
                rx_signals.push(RxSignal {
                    name: s.name.clone(),
                    codec: *codec,
                    quantity: r,
                    scale,
                    page,
                    equals,
                    idle,
                    modes,
                });
            }
            if let Binding::Sent(q) = binding {
                self.fit(&at, q, codec, scale);
                tx_signals.push(TxSignal {
                    name: s.name.clone(),
                    codec: *codec,
                    quantity: q,
                    scale,
                    wraps: binding.wraps(),
                    page,
                    modes,
                    exact_integer: modes.is_none()
                        && scale == 1.0
                        && q.is_integer()
                        && codec.is_exact_integer(),
                });
            }
            if let Some(e) = equals {
                conversion.push_str(&format!("; acts when = {}", short(e)));
            }
            if let (Some(i), Binding::Received(_)) = (idle, binding) {
                conversion.push_str(&format!("; no action at {}", short(i)));
            }
            if entry.equals.is_some() && !matches!(binding, Binding::Received(_)) {
                self.error(format!("{at}: `equals` is for received command signals"));
            }
            if entry.idle.is_some() && !matches!(binding, Binding::Received(_)) {
                self.error(format!("{at}: `idle` is for received command signals"));
            }
            lines.push(SignalLine {
                signal: s.name.clone(),
                binding: binding.name().into(),
                page,
                bits: match codec.raw {
                    crate::can::signal::Raw::Float => format!("{} float32", bits_text(s)),
                    crate::can::signal::Raw::Double => format!("{} float64", bits_text(s)),
                    _ => bits_text(s),
                },
                scale: format!(
                    "raw x {} + {}{}",
                    short(s.factor),
                    short(s.offset),
                    if s.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", s.unit)
                    }
                ),
                conversion,
            });
        }
        let mux = mux_signal.map(|(s, codec)| {
            let bound: Vec<u64> = {
                let mut p: Vec<u64> = lines.iter().filter_map(|l| l.page).collect();
                p.sort_unstable();
                p.dedup();
                p
            };
            let all: Vec<u64> = {
                let mut p: Vec<u64> = m.signals.iter().filter_map(page_of).collect();
                p.sort_unstable();
                p.dedup();
                p
            };
            let pages =
                e.pages
                    .clone()
                    .unwrap_or_else(|| match (bound.is_empty(), all.is_empty()) {
                        (false, _) => bound,
                        (true, false) => all,
                        (true, true) => vec![0],
                    });
            Mux {
                codec,
                signal: s.name.clone(),
                pages,
            }
        });
        if let Some(mx) = &mux {
            if mx.pages.is_empty() {
                self.error(format!("[{here}] mux-pages: at least one page"));
                return;
            }
            let max = crate::can::bits::low_mask(mx.codec.bits);
            if let Some(p) = mx.pages.iter().find(|p| **p > max) {
                self.error(format!(
                    "[{here}] mux-pages: {p} does not fit {}'s {} bits",
                    mx.signal, mx.codec.bits
                ));
            }
        } else if e.pages.is_some() {
            self.error(format!("[{here}] mux-pages: {} has no multiplexor", m.name));
        }
        let bound: Vec<i64> = codecs
            .iter()
            .filter(|(s, _)| {
                e.signals.contains_key(&s.name) || mux.as_ref().is_some_and(|x| x.signal == s.name)
            })
            .flat_map(|(_, c)| c.positions())
            .collect();
        let e2e = self.protection(
            &here,
            e,
            e2e_parsed,
            send,
            &bound,
            payload,
            counter.is_some(),
            &mut checksum,
        );
        let mut line = MessageLine {
            name: m.name.clone(),
            id: id.id,
            extended: id.extended,
            fd,
            send,
            dlc: id.len,
            rate_hz: None,
            cycle: String::new(),
            signals: lines,
            notes: Vec::new(),
        };
        if let Some((p, max_delta)) = &e2e {
            line.notes.push(e2e_note(p, *max_delta, send));
        }
        let dbc_cycle = self
            .dbc
            .message_attribute(m.id, "GenMsgCycleTime")
            .or_else(|| self.dbc.attribute_default("GenMsgCycleTime"))
            .and_then(number);
        if send {
            let cycle = match self.cycle(&here, e, dbc_cycle, &m.name) {
                Some(c) => c,
                None => return,
            };
            if matches!(cycle, Cycle::OnChange { .. }) && mux.is_some() {
                self.error(format!(
                    "[{here}] cycle-ms: a multiplexed message goes out page by page, not on change"
                ));
                return;
            }
            let period_s = 1.0 / self.ctx.rate_hz;
            (line.rate_hz, line.cycle) = match cycle {
                Cycle::Every(n) => (
                    Some(1.0 / (n as f64 * period_s)),
                    format!("{} ms", short(n as f64 * period_s * 1e3)),
                ),
                Cycle::OnChange { min_ticks } => (
                    Some(1.0 / (min_ticks as f64 * period_s)),
                    format!(
                        "on change, at most every {} ms",
                        short(min_ticks as f64 * period_s * 1e3)
                    ),
                ),
            };
            let mut tx = TxMessage::new(id, cycle, template, tx_signals, counter, checksum, mux);
            tx.e2e = e2e.map(|(p, _)| p);
            self.out.plan.tx.push(tx);
        } else {
            let mut bad_cycle = false;
            if let Some(CycleOption::Ms(ms)) = e.cycle
                && let Err(err) = options::check_time_ms("cycle-ms", ms)
            {
                self.error(format!("[{here}] {err}"));
                bad_cycle = true;
            }
            if e.min_gap_ms.is_some() {
                self.error(format!("[{here}] min-gap-ms: only for sent messages"));
            }
            let cycle_ms = match e.cycle {
                Some(CycleOption::Ms(ms)) => Some(ms),
                Some(CycleOption::OnChange) => None,
                None => dbc_cycle.filter(|ms| *ms > 0.0),
            };
            line.rate_hz = cycle_ms.filter(|ms| *ms > 0.0).map(|ms| 1e3 / ms);
            line.cycle = match cycle_ms {
                Some(ms) => format!("{} ms (the sender's)", short(ms)),
                None => "event (not in the load)".into(),
            };
            let supervision = match super::options::supervision(&e.options, cycle_ms) {
                _ if bad_cycle => None,
                Ok(rule) => rule,
                Err(err) => {
                    self.error(format!("[{here}] {err}"));
                    None
                }
            };
            if let Some(crate::can::supervision::OnTimeout::Safe {
                rotor: crate::rig::Rotor::Driven { rotor_rad_s },
                ..
            }) = supervision.map(|r| r.on_timeout)
                && rotor_rad_s.abs() > self.ctx.max_rotor_rad_s
            {
                self.error(format!(
                    "[{here}] safe-rotor = {rotor_rad_s}: beyond the fastest rotor the rig takes, {} rad/s",
                    short(self.ctx.max_rotor_rad_s)
                ));
            }
            if let Some(r) = &supervision {
                line.notes.push(supervision_note(r));
            }
            let mut rx = RxMessage::new(id, cycle_ms, rx_signals, counter, checksum, mux);
            rx.e2e = e2e.map(|(p, max_delta)| crate::can::e2e::Checker::new(p, max_delta));
            rx.supervisor = supervision.map(crate::can::supervision::Supervisor::new);
            self.out.plan.rx.push(rx);
        }
        if fd {
            self.out.plan.fd = true;
        }
        self.out.messages.push(line);
    }

    /// `[reaction.NAME]`: each stimulus and answer parsed; the answer's command must be one a
    /// received message carries.
    fn reactions(&mut self, entries: &BTreeMap<String, super::mapping::ReactionEntry>) {
        use crate::can::reaction::{Answer, Reaction, Stimulus};
        for (name, e) in entries {
            // `--budget reaction.NAME.p99=...` must be able to name it: no dot, not empty.
            let addressable = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !addressable {
                self.error(format!(
                    "[reaction.{name:?}]: a reaction's name is 1 or more letters, digits, '_' or '-' (no '.'), so `--budget reaction.NAME...` can name it"
                ));
                continue;
            }
            let parsed = Stimulus::parse(&e.stimulus, &crate::scenario::Action::KINDS)
                .and_then(|s| Ok((s, Answer::parse(&e.answer)?)));
            let (stimulus, answer) = match parsed {
                Ok(p) => p,
                Err(err) => {
                    self.error(format!("[reaction.{name}] {err}"));
                    continue;
                }
            };
            let within_ms = e.within_ms.unwrap_or(1000.0);
            if !(within_ms.is_finite() && within_ms > 0.0 && within_ms <= 3.6e6) {
                self.error(format!(
                    "[reaction.{name}] within-ms = {within_ms}: a time in ms, greater than 0, at most an hour"
                ));
                continue;
            }
            let carried = self
                .out
                .plan
                .rx
                .iter()
                .any(|m| m.signals.iter().any(|s| s.quantity == answer.quantity));
            if !carried {
                self.error(format!(
                    "[reaction.{name}] answer {:?}: no received message carries `{}`",
                    e.answer,
                    super::quantity::Binding::Received(answer.quantity).name()
                ));
                continue;
            }
            let within_ns = (within_ms * 1e6).round() as u64;
            self.out
                .plan
                .reactions
                .push(Reaction::new(name, stimulus, answer, within_ns));
        }
    }

    /// The message's E2E profile (`e2e`, as parsed from its options, with a receiver's largest
    /// counter step) and a plain checksum's Data ID, each checked against the message: the
    /// header must fit the frame and lie clear of every bound signal, and E2E replaces
    /// `counter` and `checksum.*`.
    #[allow(clippy::too_many_arguments)]
    fn protection(
        &mut self,
        here: &str,
        e: &MessageEntry,
        e2e: Result<Option<(crate::can::e2e::Profile, u16)>, String>,
        send: bool,
        bound: &[i64],
        payload: usize,
        has_counter: bool,
        checksum: &mut Option<ChecksumSlot>,
    ) -> Option<(crate::can::e2e::Profile, u16)> {
        use super::options;
        let mut errors = options::misplaced(&e.options, send);
        match options::data_id(&e.options) {
            Ok(Some(_)) if checksum.is_none() => {
                errors.push("data-id: only with a signal bound to checksum.*".into())
            }
            Ok(id) => {
                if let Some(c) = checksum.as_mut() {
                    c.data_id = id;
                }
            }
            Err(err) => errors.push(err),
        }
        let e2e = match e2e {
            Ok(p) => p,
            Err(err) => {
                errors.push(err);
                None
            }
        };
        if let Some((p, _)) = &e2e {
            if payload < p.min_len() {
                errors.push(format!(
                    "e2e-profile: the E2E header needs {} bytes; the message has {payload}",
                    p.min_len()
                ));
            }
            if has_counter || checksum.is_some() {
                errors.push(
                    "e2e-profile: E2E writes (and checks) its own counter and CRC; bind no signal to `counter` or `checksum.*` as well".into(),
                );
            }
            let header = options::header_bits(p);
            if bound.iter().any(|b| header.contains(b)) {
                errors.push(format!(
                    "e2e-profile: a bound signal overlaps the E2E header (bytes {}); leave the DBC's CRC and counter signals unbound",
                    match p {
                        crate::can::e2e::Profile::P05 { offset, .. } =>
                            format!("{} to {}", offset, offset + 2),
                        _ => "0 and 1".into(),
                    }
                ));
            }
        }
        let failed = !errors.is_empty();
        for err in errors {
            self.error(format!("[{here}] {err}"));
        }
        if failed { None } else { e2e }
    }

    /// A sent message's cycle in ticks: the mapping's, else the DBC's GenMsgCycleTime, else
    /// the fallback; an error (and None) when none or it is not a whole number of ticks.
    fn cycle(
        &mut self,
        here: &str,
        e: &MessageEntry,
        dbc_ms: Option<f64>,
        name: &str,
    ) -> Option<Cycle> {
        let period_ms = 1e3 / self.ctx.rate_hz;
        let ticks = |ms: f64, what: &str| -> Result<u64, String> {
            options::check_time_ms(what, ms).map_err(|e| format!("[{here}] {e}"))?;
            let n = ms / period_ms;
            if (n - n.round()).abs() > 1e-6 * n.max(1.0) || n.round() < 1.0 {
                return Err(format!(
                    "[{here}] {what}: {} ms is not a whole number of ticks of {} ms (realtime.rate-hz)",
                    crate::echo::number(ms),
                    short(period_ms)
                ));
            }
            Ok(n.round() as u64)
        };
        if e.min_gap_ms.is_some() && e.cycle != Some(CycleOption::OnChange) {
            self.error(format!(
                "[{here}] min-gap-ms: only for cycle-ms = \"on-change\""
            ));
            return None;
        }
        let result = match e.cycle {
            Some(CycleOption::Ms(ms)) => ticks(ms, "cycle-ms").map(Cycle::Every),
            Some(CycleOption::OnChange) => match e.min_gap_ms {
                Some(ms) => ticks(ms, "min-gap-ms").map(|min_ticks| Cycle::OnChange { min_ticks }),
                None => Ok(Cycle::OnChange { min_ticks: 1 }),
            },
            None => match (dbc_ms, self.ctx.fallback_rates.get(name)) {
                (_, Some(&(key, hz))) => {
                    let rate = self.ctx.rate_hz;
                    if hz > 0.0 && hz <= rate {
                        Ok(Cycle::Every((rate / hz).round().max(1.0) as u64))
                    } else {
                        Err(format!(
                            "{key} = {hz} Hz: must lie in (0, realtime.rate-hz = {rate}]"
                        ))
                    }
                }
                (Some(ms), None) => ticks(ms, "GenMsgCycleTime").map(Cycle::Every),
                (None, None) => Err(format!(
                    "[{here}]: no cycle: the DBC gives no GenMsgCycleTime; set cycle-ms (or \"on-change\")"
                )),
            },
        };
        match result {
            Ok(c) => Some(c),
            Err(err) => {
                self.error(err);
                None
            }
        }
    }

    /// Signals of one message sharing bits (in the same multiplexor page, or unmultiplexed).
    fn overlaps(&mut self, m: &Message, codecs: &[(&Signal, SignalCodec)], here: &str) {
        let placed: Vec<(&Signal, Vec<i64>)> =
            codecs.iter().map(|(s, c)| (*s, c.positions())).collect();
        for (i, (a, pa)) in placed.iter().enumerate() {
            for (b, pb) in &placed[i + 1..] {
                let (x, y) = (page_of(a), page_of(b));
                if x.is_some() && y.is_some() && x != y {
                    continue;
                }
                if let Some(bit) = pa.iter().find(|p| pb.contains(p)) {
                    self.error(format!(
                        "[{here}]: signals {} and {} of {} overlap (bit {bit})",
                        a.name, b.name, m.name
                    ));
                }
            }
        }
    }

    /// Warnings: a signal that cannot hold the quantity's range, or is coarser than it needs.
    fn fit(&mut self, at: &str, q: Sent, codec: &SignalCodec, scale: f64) {
        let c = self.ctx;
        let (lo, hi, fine) = match q {
            Sent::RollerSpeed | Sent::RollerSetpoint => (0.0, c.max_speed_m_s, 1e-3),
            Sent::LaserY => (-c.laser_range_m, c.laser_range_m, c.laser_resolution_m),
            Sent::TrueY => (-c.laser_range_m, c.laser_range_m, 1e-7),
            Sent::RollerAngle => (0.0, std::f64::consts::TAU, 1e-3),
            Sent::SimTime => (0.0, 3600.0, 1e-3),
            // 0.05 rad/s: finer than the roller speed signal gives the passive rotor (its
            // 1 mm/s is 0.16 rad/s of rotor at n = 6, r0 = 36.4 mm).
            Sent::RotorSpeed => (-c.max_rotor_rad_s, c.max_rotor_rad_s, 0.05),
            Sent::GimbalXi | Sent::TrueXi => (-0.5, 0.5, c.angle_resolution_rad),
            Sent::TruePsi => (-0.05, 0.05, c.angle_resolution_rad),
            _ => return,
        };
        let (slo, shi) = codec
            .range
            .or(codec.representable())
            .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let (qlo, qhi) = (lo * scale, hi * scale);
        if slo > qlo.min(qhi) + 1e-12 * qlo.abs() || shi < qlo.max(qhi) - 1e-12 * qhi.abs() {
            self.out.warnings.push(format!(
                "{at}: too narrow: it holds {}..{} and {} spans {}..{} {}",
                short(slo / scale),
                short(shi / scale),
                Binding::Sent(q).name(),
                short(lo),
                short(hi),
                Binding::Sent(q).dimension().si()
            ));
        }
        let step = codec.resolution() / scale.abs();
        if step > fine * (1.0 + 1e-9) {
            self.out.warnings.push(format!(
                "{at}: too coarse: one step is {} {} and {} resolves {}",
                short(step),
                Binding::Sent(q).dimension().si(),
                Binding::Sent(q).name(),
                short(fine)
            ));
        }
    }

    /// Two mapped messages of one direction with one ID (standard or extended; CAN FD or not
    /// does not tell them apart): a frame could only ever be taken for the first. Each later
    /// one is named once, with the first.
    fn duplicates(&mut self) {
        let plan = &self.out.plan;
        let mut errors = Vec::new();
        for (dir, ids) in [
            (
                "send",
                plan.tx.iter().map(|m| &m.identity).collect::<Vec<_>>(),
            ),
            ("receive", plan.rx.iter().map(|m| &m.identity).collect()),
        ] {
            for (i, b) in ids.iter().enumerate() {
                if let Some(a) = ids[..i]
                    .iter()
                    .find(|a| a.id == b.id && a.extended == b.extended)
                {
                    errors.push(format!(
                        "[{dir}.{}]: ID 0x{:X}{} is also [{dir}.{}]'s: a frame can only be one message",
                        b.name,
                        a.id,
                        if a.extended { " (extended)" } else { "" },
                        a.name
                    ));
                }
            }
        }
        self.out.errors.extend(errors);
    }

    fn filters(&mut self) {
        const EFF: u32 = 0x8000_0000;
        const EFF_MASK: u32 = 0x1FFF_FFFF;
        let plan = &mut self.out.plan;
        plan.filters = match self.ctx.listen_block {
            Some(block) => vec![block],
            None => plan
                .rx
                .iter()
                .map(|m| match m.identity.extended {
                    true => (m.identity.id | EFF, EFF_MASK | EFF),
                    false => (m.identity.id, 0x7FF | EFF),
                })
                .collect(),
        };
    }
}

fn e2e_note(p: &crate::can::e2e::Profile, max_delta: u16, send: bool) -> String {
    use crate::can::e2e::{DataIdMode, Profile};
    let what = match p {
        Profile::P01 { data_id, mode } => format!(
            "E2E Profile 1: CRC-8 SAE J1850 in byte 0, counter 0..14 in byte 1 (low nibble), Data ID 0x{data_id:04X} ({})",
            match mode {
                DataIdMode::Both => "both bytes",
                DataIdMode::Alternating => "alternating",
                DataIdMode::Low => "low byte",
                DataIdMode::Nibble => "low byte, high nibble in byte 1",
            }
        ),
        Profile::P02 { .. } => {
            "E2E Profile 2: CRC-8H2F in byte 0, counter 0..15 in byte 1 (low nibble), a Data ID per counter value".to_owned()
        }
        Profile::P05 { data_id, offset } => format!(
            "E2E Profile 5: CRC-16 CCITT-FALSE in bytes {offset}-{}, counter 0..255 in byte {}, Data ID 0x{data_id:04X}",
            offset + 1,
            offset + 2
        ),
    };
    if send {
        what
    } else {
        format!("{what}; a counter step up to {max_delta} is OK")
    }
}

fn supervision_note(r: &crate::can::supervision::Rule) -> String {
    let ms = |ns: u64| short(ns as f64 * 1e-6);
    format!(
        "supervised: {}timeout {} ms -> {}, commands again after {} valid frame(s)",
        r.cycle_ns.map_or(String::new(), |c| format!(
            "deadline {} ms (cycle + tolerance), ",
            ms(c + r.tolerance_ns)
        )),
        ms(r.timeout_ns),
        r.on_timeout.name(),
        r.recover_after
    )
}

fn label(unit: &str) -> &str {
    if unit.is_empty() { "value" } else { unit }
}

/// A number in the shortest form that reads back the same.
pub fn short(x: f64) -> String {
    let s = format!("{x}");
    if s.len() <= 12 {
        return s;
    }
    if (1e-3..1e7).contains(&x.abs()) {
        let fixed = format!("{x:.7}");
        fixed.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        format!("{x:.6e}")
    }
}
