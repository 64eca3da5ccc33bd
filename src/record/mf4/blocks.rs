//! MDF 4.10 blocks as bytes (ASAM MDF 4.1, "Block structure"): each block starts at an
//! address that is a multiple of 8 with a 24-byte header (`##XX` id, 4 reserved bytes, the
//! block's length, the number of links), then its links (file addresses, 0 = none), then its
//! data. [`Image`] lays blocks out one after another in memory and patches a link once the
//! block it points to is placed; the recorder writes the image once and appends records after it.
//! Pure: no I/O.

/// The identification block is not a regular block: 64 bytes at address 0.
pub const ID_LEN: usize = 64;
/// Where `id_unfin_flags` lies in the identification block.
pub const ID_UNFIN_FLAGS: usize = 60;
/// `id_file` of a file being written ("unfinalised") and of a complete one.
pub const ID_UNFINISHED: &[u8; 8] = b"UnFinMF ";
pub const ID_FINISHED: &[u8; 8] = b"MDF     ";
/// `id_unfin_flags` while writing: the cycle counters of the CG blocks and the length of the
/// last DT block need updating (a reader recomputes them from the file's end).
pub const UNFIN_CYCLE_COUNTERS: u16 = 1;
pub const UNFIN_LAST_DT_LENGTH: u16 = 1 << 2;

/// A block header's length.
pub const HEADER_LEN: u64 = 24;

/// The identification block of an MDF 4.10 file written by `program` (8 characters at most).
pub fn identification(program: &str, unfin_flags: u16) -> [u8; ID_LEN] {
    let mut b = [0u8; ID_LEN];
    b[0..8].copy_from_slice(if unfin_flags == 0 {
        ID_FINISHED
    } else {
        ID_UNFINISHED
    });
    b[8..16].copy_from_slice(b"4.10    ");
    let mut prog = [b' '; 8];
    let n = program.len().min(8);
    prog[..n].copy_from_slice(&program.as_bytes()[..n]);
    b[16..24].copy_from_slice(&prog);
    b[28..30].copy_from_slice(&410u16.to_le_bytes());
    b[ID_UNFIN_FLAGS..ID_UNFIN_FLAGS + 2].copy_from_slice(&unfin_flags.to_le_bytes());
    b
}

/// Blocks laid out in order from the end of the identification block.
pub struct Image {
    pub bytes: Vec<u8>,
}

impl Default for Image {
    fn default() -> Self {
        Self::new()
    }
}

impl Image {
    /// An image whose first `ID_LEN` bytes are left for the identification block.
    pub fn new() -> Self {
        Self {
            bytes: vec![0; ID_LEN],
        }
    }

    /// Appends a block at the next multiple of 8 and returns its address.
    pub fn add(&mut self, id: &[u8; 4], links: &[u64], data: &[u8]) -> u64 {
        self.align();
        let at = self.bytes.len() as u64;
        let len = HEADER_LEN + 8 * links.len() as u64 + data.len() as u64;
        self.bytes.extend_from_slice(b"##");
        self.bytes.extend_from_slice(&id[2..]);
        self.bytes.extend_from_slice(&[0; 4]);
        self.bytes.extend_from_slice(&len.to_le_bytes());
        self.bytes
            .extend_from_slice(&(links.len() as u64).to_le_bytes());
        for l in links {
            self.bytes.extend_from_slice(&l.to_le_bytes());
        }
        self.bytes.extend_from_slice(data);
        at
    }

    /// A TX block (UTF-8, zero-terminated, padded to a multiple of 8); 0 for an empty text.
    pub fn text(&mut self, s: &str) -> u64 {
        self.string_block(b"##TX", s)
    }

    /// An MD block (XML metadata).
    pub fn metadata(&mut self, xml: &str) -> u64 {
        self.string_block(b"##MD", xml)
    }

    fn string_block(&mut self, id: &[u8; 4], s: &str) -> u64 {
        if s.is_empty() {
            return 0;
        }
        let mut data = s.as_bytes().to_vec();
        data.push(0);
        while !data.len().is_multiple_of(8) {
            data.push(0);
        }
        self.add(id, &[], &data)
    }

    /// Sets link `index` of the block at `block` to `target`.
    pub fn link(&mut self, block: u64, index: usize, target: u64) {
        let at = (block + HEADER_LEN) as usize + 8 * index;
        self.bytes[at..at + 8].copy_from_slice(&target.to_le_bytes());
    }

    pub fn align(&mut self) {
        while !self.bytes.len().is_multiple_of(8) {
            self.bytes.push(0);
        }
    }

    pub fn len(&self) -> u64 {
        self.bytes.len() as u64
    }

    pub fn is_empty(&self) -> bool {
        self.bytes.len() <= ID_LEN
    }
}

/// XML special characters escaped, for a text inside an MD block.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// The data of the blocks the recording uses, field by field as ASAM MDF 4.1 lays them out.
pub mod data {
    /// HD: start time (ns since the Unix epoch, UTC), no time zone offset, no flags.
    pub fn header(start_time_ns: u64) -> Vec<u8> {
        let mut d = Vec::with_capacity(32);
        d.extend_from_slice(&start_time_ns.to_le_bytes());
        d.extend_from_slice(&0i16.to_le_bytes()); // hd_tz_offset_min
        d.extend_from_slice(&0i16.to_le_bytes()); // hd_dst_offset_min
        d.push(0); // hd_time_flags: UTC, no offsets
        d.push(0); // hd_time_class: local PC reference time
        d.push(0); // hd_flags: start angle and distance invalid
        d.push(0);
        d.extend_from_slice(&0f64.to_le_bytes()); // hd_start_angle_rad
        d.extend_from_slice(&0f64.to_le_bytes()); // hd_start_distance_m
        d
    }

    /// FH: the time of the change (ns since the Unix epoch, UTC).
    pub fn file_history(time_ns: u64) -> Vec<u8> {
        let mut d = Vec::with_capacity(16);
        d.extend_from_slice(&time_ns.to_le_bytes());
        d.extend_from_slice(&0i16.to_le_bytes());
        d.extend_from_slice(&0i16.to_le_bytes());
        d.push(0);
        d.extend_from_slice(&[0; 3]);
        d
    }

    /// DG: the size of the record IDs, bytes.
    pub fn data_group(record_id_len: u8) -> Vec<u8> {
        let mut d = vec![record_id_len];
        d.extend_from_slice(&[0; 7]);
        d
    }

    /// CG: bus event channel group (the CAN frames, bus logging).
    pub const CG_BUS_EVENT: u16 = 1 << 1;
    /// CG: only plain bus events (frames of any ID in the one group).
    pub const CG_PLAIN_BUS_EVENT: u16 = 1 << 2;
    /// Where `cg_cycle_count` lies in a CG block, from its start.
    pub const CG_CYCLE_COUNT_AT: u64 = 24 + 6 * 8 + 8;

    /// CG: record ID, cycle count, flags, record bytes (no invalidation bytes).
    pub fn channel_group(record_id: u64, cycles: u64, flags: u16, data_bytes: u32) -> Vec<u8> {
        let mut d = Vec::with_capacity(32);
        d.extend_from_slice(&record_id.to_le_bytes());
        d.extend_from_slice(&cycles.to_le_bytes());
        d.extend_from_slice(&flags.to_le_bytes());
        // cg_path_separator: '.', as in CAN_DataFrame.ID.
        d.extend_from_slice(&u16::from(b'.').to_le_bytes());
        d.extend_from_slice(&[0; 4]);
        d.extend_from_slice(&data_bytes.to_le_bytes());
        d.extend_from_slice(&0u32.to_le_bytes());
        d
    }

    /// SI: a source of type BUS on a CAN bus.
    pub const SOURCE_BUS: u8 = 2;
    pub const SOURCE_TOOL: u8 = 4;
    pub const BUS_NONE: u8 = 0;
    pub const BUS_CAN: u8 = 2;
    /// SI: simulated source (flag bit 0).
    pub const SOURCE_SIMULATED: u8 = 1;

    pub fn source(source_type: u8, bus_type: u8, flags: u8) -> Vec<u8> {
        let mut d = vec![source_type, bus_type, flags];
        d.extend_from_slice(&[0; 5]);
        d
    }

    /// CN channel types.
    pub const CN_VALUE: u8 = 0;
    pub const CN_MASTER: u8 = 2;
    /// CN sync types.
    pub const SYNC_NONE: u8 = 0;
    pub const SYNC_TIME: u8 = 1;
    /// CN data types (little-endian).
    pub const UNSIGNED: u8 = 0;
    pub const SIGNED: u8 = 2;
    pub const REAL: u8 = 4;
    pub const BYTE_ARRAY: u8 = 10;
    /// CN flag: a bus event channel (bus logging).
    pub const CN_BUS_EVENT: u32 = 1 << 10;

    /// What a CN block's data says of its channel.
    #[derive(Clone, Copy, Debug)]
    pub struct Channel {
        pub channel_type: u8,
        pub sync_type: u8,
        pub data_type: u8,
        pub bit_offset: u8,
        pub byte_offset: u32,
        pub bit_count: u32,
        pub flags: u32,
    }

    pub fn channel(c: &Channel) -> Vec<u8> {
        let mut d = Vec::with_capacity(72);
        d.extend_from_slice(&[c.channel_type, c.sync_type, c.data_type, c.bit_offset]);
        d.extend_from_slice(&c.byte_offset.to_le_bytes());
        d.extend_from_slice(&c.bit_count.to_le_bytes());
        d.extend_from_slice(&c.flags.to_le_bytes());
        d.extend_from_slice(&0u32.to_le_bytes()); // cn_inval_bit_pos
        d.push(0); // cn_precision
        d.push(0);
        d.extend_from_slice(&0u16.to_le_bytes()); // cn_attachment_count
        for _ in 0..6 {
            // value range and limits: not valid (no flag says they are)
            d.extend_from_slice(&0f64.to_le_bytes());
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_aligned_and_say_their_length() {
        let mut img = Image::new();
        let tx = img.text("abc");
        assert_eq!(tx, 64);
        assert_eq!(&img.bytes[64..68], b"##TX");
        // 24 + "abc\0" padded to 8.
        assert_eq!(
            u64::from_le_bytes(img.bytes[72..80].try_into().unwrap()),
            32
        );
        let b = img.add(b"##DG", &[0, 0, 0, 0], &data::data_group(1));
        assert_eq!(b % 8, 0);
        assert_eq!(img.len() - b, 64);
        img.link(b, 1, 0x1234);
        assert_eq!(
            u64::from_le_bytes(
                img.bytes[(b + 32) as usize..(b + 40) as usize]
                    .try_into()
                    .unwrap()
            ),
            0x1234
        );
        assert_eq!(img.text(""), 0);
    }

    #[test]
    fn block_data_lengths_are_the_standards() {
        // Whole block lengths of ASAM MDF 4.1: HD 104, FH 56, DG 64, CG 104, SI 56, CN 160.
        let mut img = Image::new();
        for (id, links, data, len) in [
            (b"##HD", 6, data::header(1), 104),
            (b"##FH", 2, data::file_history(1), 56),
            (b"##DG", 4, data::data_group(1), 64),
            (b"##CG", 6, data::channel_group(1, 2, 3, 4), 104),
            (b"##SI", 3, data::source(2, 2, 1), 56),
            (
                b"##CN",
                8,
                data::channel(&data::Channel {
                    channel_type: 0,
                    sync_type: 0,
                    data_type: 4,
                    bit_offset: 0,
                    byte_offset: 0,
                    bit_count: 64,
                    flags: 0,
                }),
                160,
            ),
        ] {
            let at = img.add(id, &vec![0; links], &data);
            assert_eq!(img.len() - at, len, "{}", String::from_utf8_lossy(id));
        }
    }

    #[test]
    fn identification_names_version_and_state() {
        let id = identification("rig-sim", UNFIN_CYCLE_COUNTERS | UNFIN_LAST_DT_LENGTH);
        assert_eq!(&id[0..8], b"UnFinMF ");
        assert_eq!(&id[8..16], b"4.10    ");
        assert_eq!(&id[16..24], b"rig-sim ");
        assert_eq!(u16::from_le_bytes([id[28], id[29]]), 410);
        assert_eq!(u16::from_le_bytes([id[60], id[61]]), 5);
        assert_eq!(&identification("rig-sim", 0)[0..8], b"MDF     ");
    }
}
