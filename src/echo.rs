//! User input as error messages quote it: cut to a length a terminal shows, with the whole
//! input's size, control characters escaped; numbers in compact form. A 10 MB field or a
//! run of NULs in a config file stays one readable line of the error.

use std::fmt;

/// The characters of input a message quotes before it says how long the rest is.
pub const QUOTED_CHARS: usize = 60;

/// `s` quoted as Rust's `{:?}` does (control characters escaped), cut after
/// [`QUOTED_CHARS`] characters with its size: `"aaaa…" (10485760 bytes)`.
pub struct Quoted<'a>(pub &'a str);

impl fmt::Display for Quoted<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0;
        match s.char_indices().nth(QUOTED_CHARS) {
            None => write!(f, "{s:?}"),
            Some((cut, _)) => {
                let head = format!("{:?}", &s[..cut]);
                write!(f, "{}…\" ({} bytes)", &head[..head.len() - 1], s.len())
            }
        }
    }
}

/// The longest line of an error message printed whole; a longer one (input a message quoted
/// whole, a parser's excerpt of a 10 MB line) keeps its first and last [`KEPT_CHARS`]
/// characters (the reason usually ends the line) around the size of what was cut.
pub const LONGEST_LINE: usize = 400;
pub const KEPT_CHARS: usize = 150;

/// An error message as the terminal gets it: control characters but tabs and newlines
/// escaped, each line longer than [`LONGEST_LINE`] characters cut in its middle.
pub fn message(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(64 * 1024));
    for (i, line) in text.split('\n').enumerate() {
        if i > 0 {
            out.push('\n');
        }
        let n = line.chars().count();
        let push = |out: &mut String, part: &str| {
            for c in part.chars() {
                match c {
                    '\t' => out.push(c),
                    c if c.is_control() => out.extend(c.escape_default()),
                    c => out.push(c),
                }
            }
        };
        if n <= LONGEST_LINE {
            push(&mut out, line);
            continue;
        }
        let head_end = line
            .char_indices()
            .nth(KEPT_CHARS)
            .map_or(line.len(), |(b, _)| b);
        let tail_start = line
            .char_indices()
            .nth(n - KEPT_CHARS)
            .map_or(line.len(), |(b, _)| b);
        push(&mut out, &line[..head_end]);
        out.push_str(&format!(" …[{} bytes cut]… ", tail_start - head_end));
        push(&mut out, &line[tail_start..]);
    }
    out
}

/// A number as a message prints it: the shortest text that reads back (`1e300`, not 301
/// digits; `0.25` as ever).
pub fn number(x: f64) -> String {
    crate::ipc::csv::Shortest(x).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_input_is_cut_with_its_size_and_controls_are_escaped() {
        assert_eq!(Quoted("rate").to_string(), "\"rate\"");
        let big = "a".repeat(10 << 20);
        let q = Quoted(&big).to_string();
        assert_eq!(
            q,
            format!("\"{}…\" (10485760 bytes)", "a".repeat(QUOTED_CHARS))
        );
        let nuls = "\0".repeat(1000);
        let q = Quoted(&nuls).to_string();
        assert!(
            q.starts_with("\"\\0\\0") && q.ends_with("…\" (1000 bytes)"),
            "{q}"
        );
        assert!(!q.contains('\0'));
        assert_eq!(Quoted("a\u{1b}[31m").to_string(), "\"a\\u{1b}[31m\"");
        assert_eq!(number(1e300), "1e300");
        let m = message(&format!("bad line:\n{}\nend\u{7}", "x".repeat(5000)));
        let lines: Vec<&str> = m.lines().collect();
        assert_eq!(lines[0], "bad line:");
        assert_eq!(
            lines[1],
            format!("{} …[4700 bytes cut]… {}", "x".repeat(150), "x".repeat(150))
        );
        assert_eq!(lines[2], "end\\u{7}");
        assert_eq!(number(0.25), "0.25");
    }
}
