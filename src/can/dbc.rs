//! Frame layouts read from a DBC file (parsed by can-dbc), and signal decoding with them: the
//! DAQ side's view of the bus (`rig-probe can`), with every signal of every message (Intel or
//! Motorola, signed, IEEE float, CAN FD payloads) through [`super::signal::SignalCodec`].

use super::signal::{MAX_PAYLOAD, SignalCodec};
use std::collections::HashMap;
use std::path::Path;

/// The key of an extended ID in [`load`]'s map: the ID with SocketCAN's EFF flag.
pub const EXTENDED_KEY: u32 = 0x8000_0000;

/// One signal's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalLayout {
    pub name: String,
    pub codec: SignalCodec,
    /// The multiplexor page it belongs to (None: every page).
    pub page: Option<u64>,
}

/// One frame's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameLayout {
    pub name: String,
    pub dlc: u64,
    pub signals: Vec<SignalLayout>,
    /// The multiplexor switch, if the message has one.
    pub mux: Option<SignalCodec>,
}

impl FrameLayout {
    /// Every signal of the payload `data` (of a multiplexed message, the switch and the
    /// signals of the page it selects), in the DBC's order.
    pub fn values<'a>(&'a self, data: &'a [u8]) -> impl Iterator<Item = (&'a str, f64)> + 'a {
        let page = self.mux.map(|m| m.get_raw(data));
        self.signals
            .iter()
            .filter(move |s| s.page.is_none() || s.page == page)
            .map(move |s| (s.name.as_str(), s.codec.decode(data)))
    }

    /// Every signal of the payload `data`, by name.
    pub fn decode(&self, data: &[u8]) -> HashMap<String, f64> {
        self.values(data).map(|(n, v)| (n.to_owned(), v)).collect()
    }
}

/// Frame key (the ID; an extended one with [`EXTENDED_KEY`] set) -> layout.
pub fn load(path: &Path) -> anyhow::Result<HashMap<u32, FrameLayout>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read DBC file {}: {e}", path.display()))?;
    layouts(&text, &path.display().to_string())
}

/// The layouts of a DBC's text (`origin` names it in errors).
pub fn layouts(text: &str, origin: &str) -> anyhow::Result<HashMap<u32, FrameLayout>> {
    let dbc = super::plan::load::parse_dbc(text, origin).map_err(anyhow::Error::msg)?;
    let mut frames = HashMap::new();
    for m in &dbc.messages {
        let mut signals = Vec::new();
        let mut mux = None;
        for s in &m.signals {
            let ext = dbc.extended_value_type_for_signal(m.id, &s.name).copied();
            let codec = SignalCodec::compile(s, ext, (m.size as usize).min(MAX_PAYLOAD))
                .map_err(|e| anyhow::anyhow!("{origin}: signal {}.{}: {e}", m.name, s.name))?;
            if s.multiplexer_indicator == can_dbc::MultiplexIndicator::Multiplexor {
                mux = Some(codec);
            }
            signals.push(SignalLayout {
                name: s.name.clone(),
                codec,
                page: super::plan::compile::page_of(s),
            });
        }
        let key = match m.id {
            can_dbc::MessageId::Standard(id) => u32::from(id),
            can_dbc::MessageId::Extended(id) => id | EXTENDED_KEY,
        };
        frames.insert(
            key,
            FrameLayout {
                name: m.name.clone(),
                dlc: m.size,
                signals,
                mux,
            },
        );
    }
    Ok(frames)
}
