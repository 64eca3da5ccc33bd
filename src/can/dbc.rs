//! Frame layouts read from a DBC file (parsed by can-dbc), and signal decoding with them: the
//! DAQ side's view of the bus, independent of the encoders in [`super::frames`].

use super::bits::{get, get_signed};
use can_dbc::{ByteOrder, Dbc, ValueType};
use std::collections::HashMap;
use std::path::Path;

/// One signal's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct SignalLayout {
    pub name: String,
    pub start: u32,
    pub bits: u32,
    pub signed: bool,
    pub factor: f64,
    pub offset: f64,
}

impl SignalLayout {
    /// The physical value of this signal in the payload `word` (little-endian bytes).
    pub fn decode(&self, word: u64) -> f64 {
        let raw = if self.signed {
            get_signed(word, self.start, self.bits) as f64
        } else {
            get(word, self.start, self.bits) as f64
        };
        raw * self.factor + self.offset
    }
}

/// One frame's layout.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameLayout {
    pub name: String,
    pub dlc: u64,
    pub signals: Vec<SignalLayout>,
}

impl FrameLayout {
    /// Every signal of the payload `data` (up to 8 bytes), in the DBC's order.
    pub fn values<'a>(&'a self, data: &[u8]) -> impl Iterator<Item = (&'a str, f64)> + 'a {
        let mut bytes = [0u8; 8];
        let n = data.len().min(8);
        bytes[..n].copy_from_slice(&data[..n]);
        let word = u64::from_le_bytes(bytes);
        self.signals
            .iter()
            .map(move |s| (s.name.as_str(), s.decode(word)))
    }

    /// Every signal of the payload `data`, by name.
    pub fn decode(&self, data: &[u8]) -> HashMap<String, f64> {
        self.values(data).map(|(n, v)| (n.to_owned(), v)).collect()
    }
}

/// Frame ID -> layout, for the little-endian (Intel) signals rig.dbc uses; a big-endian
/// signal is an error that names it.
pub fn load(path: &Path) -> anyhow::Result<HashMap<u32, FrameLayout>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read DBC file {}: {e}", path.display()))?;
    let dbc = Dbc::try_from(text.as_str())
        .map_err(|e| anyhow::anyhow!("invalid DBC file {}: {e:?}", path.display()))?;
    let mut frames = HashMap::new();
    for m in dbc.messages {
        let mut signals = Vec::new();
        for s in m.signals {
            anyhow::ensure!(
                s.byte_order == ByteOrder::LittleEndian,
                "{}: signal {}.{} is big-endian; only little-endian signals are decoded",
                path.display(),
                m.name,
                s.name
            );
            signals.push(SignalLayout {
                name: s.name,
                start: s.start_bit as u32,
                bits: s.size as u32,
                signed: s.value_type == ValueType::Signed,
                factor: s.factor,
                offset: s.offset,
            });
        }
        frames.insert(
            m.id.raw(),
            FrameLayout {
                name: m.name,
                dlc: m.size,
                signals,
            },
        );
    }
    Ok(frames)
}
