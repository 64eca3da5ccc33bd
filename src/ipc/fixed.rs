//! Text in the payloads' fixed byte fields (a fault's label, a control text, a message's
//! name): UTF-8, zero padded, with its length beside it, cut at a character boundary.

/// `s` in `N` bytes and the bytes used (cut at a character boundary).
pub fn fill<const N: usize>(s: &str) -> (u32, [u8; N]) {
    let mut buf = [0; N];
    let mut n = s.len().min(N);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    buf[..n].copy_from_slice(&s.as_bytes()[..n]);
    (n as u32, buf)
}

/// The text of a field holding `len` bytes of `buf`.
pub fn text(len: u32, buf: &[u8]) -> String {
    String::from_utf8_lossy(&buf[..(len as usize).min(buf.len())]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let (n, b) = fill::<32>("DRIVE_CMD");
        assert_eq!(text(n, &b), "DRIVE_CMD");
        let long = "é".repeat(20); // 40 bytes
        let (n, b) = fill::<32>(&long);
        assert_eq!((n, text(n, &b)), (32, "é".repeat(16)));
        let odd = format!("a{long}");
        let (n, b) = fill::<32>(&odd);
        assert_eq!((n, text(n, &b)), (31, format!("a{}", "é".repeat(15))));
    }
}
