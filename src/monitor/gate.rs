//! Who may reach the monitor and drive the rig through it.
//!
//! - **Host** (every route): the request must name this machine. On a loopback address:
//!   `localhost`, any 127.0.0.0/8 address, `[::1]`; on any other address also an IP address
//!   literal and the machine's own host name (`NAME`, `NAME.local`); on both, a
//!   `--allow-origin` host. A page of another site whose name its DNS points at this machine
//!   (DNS rebinding) sends its own name and is refused, so it can neither read the samples nor
//!   drive the rig.
//! - **Origin** (`/ws` and `POST /api/ctl`): a browser names the page a request comes from;
//!   only the monitor's own page (`http://` + the Host it was served under) or a
//!   `--allow-origin` value may open the live feed or send controls. Requests without an
//!   Origin come from programs, not from a page a user happened to open, and pass.
//! - **The token** (on a non-loopback address, `--control-token`): compared in constant time.

use axum::http::{HeaderMap, header};
use std::net::IpAddr;
use subtle::ConstantTimeEq;

/// The allow-list the checks use.
#[derive(Clone, Debug, Default)]
pub struct Gate {
    /// Listening on a loopback address: only loopback names are this machine.
    pub loopback: bool,
    /// This machine's host name (lower case; beyond loopback it may be the Host).
    pub hostname: Option<String>,
    /// `--allow-origin` values, `scheme://host[:port]`, lower case, without a trailing `/`.
    pub allowed_origins: Vec<String>,
}

/// An origin as `--allow-origin` takes it: `http://` or `https://`, a host, an optional port,
/// nothing after (a path, query or credentials are refused).
pub fn parse_origin(s: &str) -> Result<String, String> {
    let o = s.trim().trim_end_matches('/').to_ascii_lowercase();
    let rest = o
        .strip_prefix("http://")
        .or_else(|| o.strip_prefix("https://"))
        .ok_or_else(|| {
            format!("--allow-origin {s:?}: an origin starts with http:// or https://")
        })?;
    if rest.is_empty() || rest.contains(['/', '?', '#', '@', ' ']) {
        return Err(format!(
            "--allow-origin {s:?}: an origin is scheme://host[:port], nothing more"
        ));
    }
    Ok(o)
}

/// The host part of a Host header or an origin's authority (`name`, `1.2.3.4`, `[::1]`),
/// without the port.
fn host_name(authority: &str) -> &str {
    if let Some(end) = authority.strip_prefix('[').and_then(|r| r.find(']')) {
        let rest = &authority[end + 2..];
        let port_only = rest.is_empty()
            || rest
                .strip_prefix(':')
                .is_some_and(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()));
        // "[::1]junk" is no host at all.
        return if port_only { &authority[..end + 2] } else { "" };
    }
    match authority.rsplit_once(':') {
        Some((n, port)) if port.chars().all(|c| c.is_ascii_digit()) => n,
        _ => authority,
    }
}

/// Whether a host name is this machine: `localhost`, or an IP address that is loopback
/// (127.0.0.0/8, ::1, and ::ffff:127.x.y.z).
pub fn is_loopback_name(name: &str) -> bool {
    let name = name.trim_end_matches('.');
    if name.eq_ignore_ascii_case("localhost") {
        return true;
    }
    let bare = name.trim_start_matches('[').trim_end_matches(']');
    match bare.parse::<IpAddr>() {
        Ok(IpAddr::V4(a)) => a.is_loopback(),
        Ok(IpAddr::V6(a)) => {
            a.is_loopback() || a.to_ipv4_mapped().is_some_and(|v4| v4.is_loopback())
        }
        Err(_) => false,
    }
}

/// A header's text: None when absent, Err when present but not readable text (refused, not
/// taken as absent).
fn header_text(headers: &HeaderMap, name: header::HeaderName) -> Result<Option<&str>, String> {
    match headers.get(&name) {
        None => Ok(None),
        Some(h) => h
            .to_str()
            .map(Some)
            .map_err(|_| format!("the {name} header is not readable text")),
    }
}

/// This machine's host name, lower case (None when the system does not say).
pub fn machine_hostname() -> Option<String> {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into buf.
    let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    if r != 0 {
        return None;
    }
    let end = buf.iter().position(|b| *b == 0).unwrap_or(buf.len());
    let name = std::str::from_utf8(&buf[..end]).ok()?.to_ascii_lowercase();
    (!name.is_empty()).then_some(name)
}

impl Gate {
    /// The Host check; Err names what was refused.
    pub fn host(&self, headers: &HeaderMap) -> Result<(), String> {
        let host = header_text(headers, header::HOST)?.unwrap_or("");
        let name = host_name(host).trim_end_matches('.').to_ascii_lowercase();
        let allowed_origin = self.allowed_origins.iter().any(|o| {
            let authority = o.split_once("://").map_or("", |(_, a)| a);
            host_name(authority).eq_ignore_ascii_case(&name)
        });
        let ip_literal = name
            .trim_start_matches('[')
            .trim_end_matches(']')
            .parse::<IpAddr>()
            .is_ok();
        let own_name = self
            .hostname
            .as_deref()
            .is_some_and(|h| name == h || name == format!("{h}.local"));
        let allowed = !name.is_empty()
            && (is_loopback_name(&name)
                || allowed_origin
                || (!self.loopback && (ip_literal || own_name)));
        if allowed {
            Ok(())
        } else if self.loopback {
            Err(format!(
                "Host {host:?} is not this machine: the monitor listens on loopback and answers to localhost, 127.0.0.0/8 and [::1] (or a --allow-origin host)"
            ))
        } else {
            Err(format!(
                "Host {host:?} is not this machine: reach the monitor by its IP address or host name{}, or name it with --allow-origin",
                self.hostname
                    .as_deref()
                    .map(|h| format!(" ({h})"))
                    .unwrap_or_default()
            ))
        }
    }

    /// The Origin check for the live feed and the controls.
    pub fn origin(&self, headers: &HeaderMap) -> Result<(), String> {
        let Some(origin) = header_text(headers, header::ORIGIN)? else {
            return Ok(());
        };
        let o = origin.trim_end_matches('/').to_ascii_lowercase();
        // The Host passed `host` (every route checks it first), so "own" is this machine.
        let own = header_text(headers, header::HOST)?
            .map(|h| format!("http://{}", h.to_ascii_lowercase()));
        if own.as_deref() == Some(o.as_str()) || self.allowed_origins.contains(&o) {
            Ok(())
        } else {
            Err(format!(
                "Origin {origin:?} is not the monitor's own page: another site may not read the rig or drive it (a proxy in front needs --allow-origin)"
            ))
        }
    }
}

/// Compares a request's token with the configured one in constant time (for equal lengths;
/// the length itself is not secret).
pub fn token_matches(expected: &str, given: &str) -> bool {
    expected.as_bytes().ct_eq(given.as_bytes()).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_names_are_every_loopback_address() {
        for n in [
            "localhost",
            "LOCALHOST",
            "127.0.0.1",
            "127.1.2.3",
            "[::1]",
            "[::ffff:127.0.0.1]",
        ] {
            assert!(is_loopback_name(host_name(n)), "{n}");
        }
        for n in [
            "evil.example",
            "128.0.0.1",
            "10.0.0.1",
            "[::2]",
            "localhost.evil.example",
        ] {
            assert!(!is_loopback_name(host_name(n)), "{n}");
        }
        assert_eq!(host_name("[::1]:8080"), "[::1]");
        assert_eq!(host_name("[::1]junk"), "");
        assert_eq!(host_name("127.0.0.5:80"), "127.0.0.5");
    }

    #[test]
    fn origins_are_scheme_host_and_port_only() {
        assert_eq!(
            parse_origin("https://Rig.Lab.example:8443/").unwrap(),
            "https://rig.lab.example:8443"
        );
        for bad in ["rig.lab", "http://", "http://a/b", "ftp://a", "http://u@a"] {
            assert!(parse_origin(bad).is_err(), "{bad}");
        }
    }
}
