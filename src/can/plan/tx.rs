//! Sent messages: each tick, the due ones are encoded from the rig's quantities.

use super::quantity::{Inputs, Sent};
use super::{ChecksumSlot, Cycle, Identity, Mux};
use crate::can::frame::{MAX_DATA, RawFrame};
use crate::can::protect::next_counter;
use crate::can::signal::SignalCodec;

/// One bound signal of a sent message.
#[derive(Clone, Debug, PartialEq)]
pub struct TxSignal {
    pub name: String,
    pub codec: SignalCodec,
    pub quantity: Sent,
    /// Signal units per SI unit.
    pub scale: f64,
    pub wraps: bool,
    /// The multiplexor page it belongs to (None: every page).
    pub page: Option<u64>,
    /// The rotor mode's (passive, driven) values from the signal's value table.
    pub modes: Option<(f64, f64)>,
    /// An integer quantity into an integer signal as it is (no mode table, scale, factor or
    /// offset): written without passing through f64. Decided at compile time.
    pub exact_integer: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TxMessage {
    pub identity: Identity,
    pub cycle: Cycle,
    /// The payload before any bound signal is written: unbound signals at their start value.
    pub template: [u8; MAX_DATA],
    pub signals: Vec<TxSignal>,
    pub counter: Option<SignalCodec>,
    pub checksum: Option<ChecksumSlot>,
    pub mux: Option<Mux>,
    /// AUTOSAR E2E protection, written after every other signal.
    pub e2e: Option<crate::can::e2e::Profile>,
    next_e2e_counter: u16,
    next_counter: u64,
    next_page: usize,
    last_payload: Option<[u8; MAX_DATA]>,
    last_sent_tick: u64,
    /// The bus's lost frames when this message last went out (`status.can-dropped`).
    dropped_seen: u64,
    /// Frames encoded (before bus faults).
    pub encoded: u64,
    /// Values clipped to their signal's range.
    pub clipped: u64,
}

impl TxMessage {
    pub fn new(
        identity: Identity,
        cycle: Cycle,
        template: [u8; MAX_DATA],
        signals: Vec<TxSignal>,
        counter: Option<SignalCodec>,
        checksum: Option<ChecksumSlot>,
        mux: Option<Mux>,
    ) -> Self {
        Self {
            identity,
            cycle,
            template,
            signals,
            counter,
            checksum,
            mux,
            e2e: None,
            next_e2e_counter: 0,
            next_counter: 0,
            next_page: 0,
            last_payload: None,
            last_sent_tick: 0,
            dropped_seen: 0,
            encoded: 0,
            clipped: 0,
        }
    }

    /// Whether a cyclic message is due at `tick`.
    #[inline]
    pub fn due(&self, tick: u64) -> bool {
        match self.cycle {
            Cycle::Every(n) => tick.is_multiple_of(n),
            Cycle::OnChange { min_ticks } => {
                self.last_payload.is_none() || tick >= self.last_sent_tick + min_ticks
            }
        }
    }

    /// This tick's frame, or None when an on-change message has not changed.
    #[inline]
    pub fn encode(&mut self, x: &Inputs) -> Option<RawFrame> {
        let mut f = RawFrame {
            id: self.identity.id,
            extended: self.identity.extended,
            fd: self.identity.fd,
            len: self.identity.len,
            data: self.template,
        };
        let page = self.mux.as_ref().map(|m| {
            let page = m.pages[self.next_page % m.pages.len()];
            m.codec.put_raw_bits(&mut f.data, page);
            page
        });
        for s in &self.signals {
            if s.page.is_some() && s.page != page {
                continue;
            }
            if s.exact_integer
                && let Some(i) = s.quantity.integer(x)
            {
                if s.codec.encode_integer(&mut f.data, i, s.wraps) {
                    self.clipped += 1;
                }
                continue;
            }
            let v = match s.modes {
                Some((passive, driven)) => match s.quantity.value(x) {
                    0.0 => passive,
                    _ => driven,
                },
                None if s.quantity == Sent::CanDropped => {
                    f64::from(u8::from(x.dropped_total > self.dropped_seen))
                }
                None => s.quantity.value(x) * s.scale,
            };
            if s.wraps {
                s.codec.encode_wrapping(&mut f.data, v);
            } else if s.codec.encode(&mut f.data, v) {
                self.clipped += 1;
            }
        }
        if let Cycle::OnChange { .. } = self.cycle {
            if self.last_payload == Some(f.data) {
                return None;
            }
            self.last_payload = Some(f.data);
            self.last_sent_tick = x.tick;
        }
        if let Some(m) = &self.mux {
            self.next_page = (self.next_page + 1) % m.pages.len();
        }
        self.dropped_seen = x.dropped_total;
        if let Some(c) = &self.counter {
            c.put_raw_bits(&mut f.data, self.next_counter);
            self.next_counter = next_counter(self.next_counter, c.bits.min(32));
        }
        if let Some(c) = self.checksum {
            let sum = c.of(f.payload());
            f.data[c.byte] = sum;
        }
        if let Some(p) = &self.e2e {
            let len = usize::from(f.len);
            p.protect(&mut f.data[..len], self.next_e2e_counter);
            self.next_e2e_counter = (self.next_e2e_counter + 1) % p.counter_modulus();
        }
        self.encoded += 1;
        Some(f)
    }
}
