//! The monitor's access control through its real HTTP server (docs/monitor.md, "Access"): plain HTTP/1.1 over TCP, as a browser or a hostile page would send it. A foreign
//! Host (DNS rebinding) and a foreign Origin are refused, the right token drives the daemon
//! and a wrong one does not, a non-loopback address without a token is read-only, and the
//! caps on pages and on what a page may send hold.

mod common;

use common::{RIG_SIM, cmd, instance, until_ready};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::time::Duration;

/// A monitor of `inst` on `listen` (port 0: the kernel's choice) with `extra` options; returns
/// it and the port it serves on, read from its readiness line.
// The child goes back to the caller, who stops it.
#[allow(clippy::zombie_processes)]
fn monitor(inst: &str, listen: &str, extra: &[&str]) -> (Child, u16) {
    let mut child = cmd(
        RIG_SIM,
        &[
            "monitor",
            "--instance",
            inst,
            "--listen",
            listen,
            "--duration",
            "60",
        ],
    )
    .args(extra)
    .stderr(Stdio::piped())
    .spawn()
    .expect("start the monitor");
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "the monitor ended before serving"
        );
        if let Some(rest) = line.split("serving http://").nth(1) {
            let addr = rest.split('/').next().unwrap();
            let port = addr.rsplit(':').next().unwrap().parse().unwrap();
            std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
            return (child, port);
        }
    }
}

/// One request; returns the status code and the body.
fn request(port: u16, head: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let text = format!(
        "{head}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(text.as_bytes()).unwrap();
    let mut out = Vec::new();
    // A WebSocket upgrade stays open: read the status line and headers only.
    let mut buf = [0u8; 4096];
    loop {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
        if out.starts_with(b"HTTP/1.1 101") && out.windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
    }
    let text = String::from_utf8_lossy(&out).to_string();
    let code = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
    (code, body)
}

fn ws_head(host: &str, origin: Option<&str>) -> String {
    let mut h = format!(
        "GET /ws HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13"
    );
    if let Some(o) = origin {
        h.push_str(&format!("\r\nOrigin: {o}"));
    }
    h
}

fn ctl(port: u16, host: &str, origin: Option<&str>, token: &str) -> (u16, String) {
    let mut head =
        format!("POST /api/ctl HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json");
    if let Some(o) = origin {
        head.push_str(&format!("\r\nOrigin: {o}"));
    }
    request(
        port,
        &head,
        &format!(r#"{{"words": "status", "token": "{token}"}}"#),
    )
}

fn daemon(inst: &str) -> (Child, std::thread::JoinHandle<String>) {
    let mut d = common::lockstep(inst, "1", "60", &[])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rest = until_ready(&mut d);
    (d, rest)
}

/// Waits (up to 30 s, a readiness wait, not a timing) until `f` holds.
fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while !f() {
        assert!(std::time::Instant::now() < deadline, "never: {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn stop(mut c: Child) {
    let _ = c.kill();
    let _ = c.wait();
}

#[test]
fn a_loopback_monitor_answers_only_its_own_host_and_origin() {
    let inst = instance("mon-access");
    let (d, _rest) = daemon(&inst);
    let (m, port) = monitor(&inst, "127.0.0.1:0", &[]);
    let own = format!("127.0.0.1:{port}");
    let own_origin = format!("http://{own}");
    // The page and its own feed and controls.
    assert_eq!(
        request(port, &format!("GET / HTTP/1.1\r\nHost: {own}"), "").0,
        200
    );
    assert_eq!(request(port, &ws_head(&own, Some(&own_origin)), "").0, 101);
    assert_eq!(
        request(
            port,
            &ws_head(
                &format!("localhost:{port}"),
                Some(&format!("http://localhost:{port}"))
            ),
            ""
        )
        .0,
        101
    );
    // Any loopback address is this machine, not three literal names.
    let (code, body) = ctl(port, &format!("127.8.9.10:{port}"), None, "");
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("\"status\":0"), "{body}");
    let (code, body) = ctl(port, &own, Some(&own_origin), "");
    assert_eq!(code, 200, "{body}");
    // DNS rebinding: another site's name, on every route.
    for path in ["/", "/api/status", "/api/samples.csv?seconds=1"] {
        let (code, body) = request(
            port,
            &format!("GET {path} HTTP/1.1\r\nHost: evil.example:{port}"),
            "",
        );
        assert_eq!(code, 403, "{path}: {body}");
        assert!(body.contains("is not this machine"), "{body}");
    }
    assert_eq!(
        request(port, &ws_head(&format!("evil.example:{port}"), None), "").0,
        403
    );
    // A foreign page (its Origin) may neither read the feed nor drive the rig.
    let (code, body) = request(port, &ws_head(&own, Some("http://evil.example")), "");
    assert_eq!(code, 403, "{body}");
    assert!(body.contains("is not the monitor's own page"), "{body}");
    let (code, body) = ctl(port, &own, Some("http://evil.example"), "");
    assert_eq!(code, 403, "{body}");
    let (code, _) = ctl(port, &own, Some("null"), "");
    assert_eq!(code, 403);
    let (_, status) = request(
        port,
        &format!("GET /api/status HTTP/1.1\r\nHost: {own}"),
        "",
    );
    let v: serde_json::Value = serde_json::from_str(&status).unwrap();
    assert_eq!(v["refused"]["host"], 4, "{v}");
    assert_eq!(v["refused"]["origin"], 3, "{v}");
    stop(m);
    // A proxy's origin, allowed by name.
    let (m, port) = monitor(
        &inst,
        "127.0.0.1:0",
        &["--allow-origin", "https://rig.lab.example"],
    );
    assert_eq!(
        request(
            port,
            &ws_head("rig.lab.example", Some("https://rig.lab.example")),
            ""
        )
        .0,
        101
    );
    assert_eq!(
        request(
            port,
            &ws_head("rig.lab.example", Some("https://other.example")),
            ""
        )
        .0,
        403
    );
    stop(m);
    stop(d);
}

#[test]
fn beyond_loopback_the_token_decides() {
    let inst = instance("mon-token");
    let (d, _rest) = daemon(&inst);
    // No token: read-only.
    let (m, port) = monitor(&inst, "0.0.0.0:0", &[]);
    let (code, body) = ctl(port, &format!("10.1.2.3:{port}"), None, "");
    assert_eq!(code, 403, "{body}");
    assert!(body.contains("read-only"), "{body}");
    // Beyond loopback too, a name that is not this machine's is refused (DNS rebinding), on
    // every path; an IP address and the machine's own name pass, and so does a name given
    // with --allow-origin.
    for path in ["/", "/api/status", "/api/samples.csv?seconds=1"] {
        let head = format!("GET {path} HTTP/1.1\r\nHost: evil.example:{port}");
        let (code, body) = request(port, &head, "");
        assert_eq!(code, 403, "{path}: {body}");
        assert!(body.contains("is not this machine"), "{body}");
    }
    let evil = format!("evil.example:{port}");
    let evil_origin = format!("http://{evil}");
    assert_eq!(
        request(port, &ws_head(&evil, Some(&evil_origin)), "").0,
        403
    );
    let get = |host: &str| request(port, &format!("GET / HTTP/1.1\r\nHost: {host}"), "").0;
    assert_eq!(get(&format!("10.1.2.3:{port}")), 200);
    let own = rig_sim::monitor::gate::machine_hostname().unwrap();
    assert_eq!(get(&format!("{own}:{port}")), 200);
    assert_eq!(get(&format!("rig.lab:{port}")), 403);
    stop(m);
    let (m, port) = monitor(&inst, "0.0.0.0:0", &["--allow-origin", "http://rig.lab"]);
    let get = |host: &str| request(port, &format!("GET / HTTP/1.1\r\nHost: {host}"), "").0;
    assert_eq!(get(&format!("rig.lab:{port}")), 200);
    stop(m);
    let dir = common::temp("mon-token");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("token");
    std::fs::write(&file, "correct-horse-battery\n").unwrap();
    let (m, port) = monitor(
        &inst,
        "0.0.0.0:0",
        &["--control-token-file", file.to_str().unwrap()],
    );
    let host = format!("10.1.2.3:{port}");
    let (code, body) = ctl(port, &host, None, "correct-horse-battery");
    assert_eq!(code, 200, "{body}");
    assert!(body.contains("\"status\":0"), "{body}");
    for wrong in [
        "",
        "correct-horse-batterz",
        "correct-horse-battery-and-more",
    ] {
        let (code, body) = ctl(port, &host, None, wrong);
        assert_eq!(code, 403, "{wrong}: {body}");
        assert!(body.contains("wrong or missing control token"), "{body}");
    }
    // The right token from a foreign page is still refused.
    let (code, _) = ctl(
        port,
        &host,
        Some("http://evil.example"),
        "correct-horse-battery",
    );
    assert_eq!(code, 403);
    stop(m);
    stop(d);
}

#[test]
fn pages_and_page_messages_are_capped() {
    let inst = instance("mon-caps");
    let (m, port) = monitor(&inst, "127.0.0.1:0", &[]);
    let own = format!("127.0.0.1:{port}");
    // Sixteen pages at once; the seventeenth is refused.
    let mut pages = Vec::new();
    for _ in 0..16 {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.write_all(format!("{}\r\n\r\n", ws_head(&own, None)).as_bytes())
            .unwrap();
        let mut r = BufReader::new(s.try_clone().unwrap());
        let mut status = String::new();
        r.read_line(&mut status).unwrap();
        assert!(status.starts_with("HTTP/1.1 101"), "{status}");
        pages.push((s, r));
    }
    // The server counts a page once its upgrade ran: ask until the count shows all sixteen.
    let status = || {
        let (_, body) = request(
            port,
            &format!("GET /api/status HTTP/1.1\r\nHost: {own}"),
            "",
        );
        serde_json::from_str::<serde_json::Value>(&body).unwrap()
    };
    let open = |v: serde_json::Value| {
        v["clients"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["open"] == true)
            .count()
    };
    wait_until("16 pages open", || open(status()) == 16);
    let (code, body) = request(port, &ws_head(&own, None), "");
    assert_eq!(code, 503, "{body}");
    assert_eq!(status()["refused"]["pages"], 1);
    // A message above 64 KiB closes that page's connection (one masked text frame).
    let (s, r) = &mut pages[0];
    let payload = vec![b'x'; 70 * 1024];
    let mut frame = vec![0x81, 0xFF];
    frame.extend_from_slice(&(payload.len() as u64).to_be_bytes());
    frame.extend_from_slice(&[0, 0, 0, 0]);
    frame.extend_from_slice(&payload);
    let _ = s.write_all(&frame);
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut sink = Vec::new();
    let _ = r.read_to_end(&mut sink);
    wait_until("the oversized page closed", || open(status()) == 15);
    // A latency list longer than one message may carry: the rest ignored and counted.
    let (s, _) = &mut pages[1];
    let list: Vec<String> = (0..1500).map(|i| (100 + i % 50).to_string()).collect();
    let text = format!(r#"{{"type":"latency","us":[{}]}}"#, list.join(","));
    let mut frame = vec![0x81, 0xFE];
    frame.extend_from_slice(&(text.len() as u16).to_be_bytes());
    frame.extend_from_slice(&[0, 0, 0, 0]);
    frame.extend_from_slice(text.as_bytes());
    s.write_all(&frame).unwrap();
    wait_until("the latencies counted", || {
        status()["latency_us"]["count"] == 1000
    });
    assert_eq!(status()["refused"]["latencies"], 500);
    drop(pages);
    stop(m);
}

/// Two CSV downloads at once: a client that does not read holds its slot until the body is
/// sent, so a third request gets 503 while two are stalled, and a slot comes back when a
/// stalled client goes away.
#[test]
fn downloads_are_capped_while_they_are_sent() {
    let inst = instance("mon-csv");
    let mut d = common::lockstep(&inst, "1", "60", &["--rate", "10000"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _rest = until_ready(&mut d);
    let (m, port) = monitor(&inst, "127.0.0.1:0", &[]);
    let own = format!("127.0.0.1:{port}");
    let status = || {
        let (_, body) = request(
            port,
            &format!("GET /api/status HTTP/1.1\r\nHost: {own}"),
            "",
        );
        serde_json::from_str::<serde_json::Value>(&body).unwrap()
    };
    // 6 s at 10 kHz: about 15 MB of CSV, far more than the sockets' buffers hold (loopback
    // send buffers grow to 4 MB: 2 s, 5 MB, once fitted and let a slot go, under load).
    wait_until("6 s of samples", || {
        status()["received"].as_u64().unwrap() > 65_000
    });
    let stalled = || -> socket2::Socket {
        let s = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
        // A small receive buffer, never read: the server's write stays pending.
        s.set_recv_buffer_size(4096).unwrap();
        s.connect(&std::net::SocketAddr::from(([127, 0, 0, 1], port)).into())
            .unwrap();
        let mut t: TcpStream = s.try_clone().unwrap().into();
        let head = format!("GET /api/samples.csv?seconds=6 HTTP/1.1\r\nHost: {own}\r\n\r\n");
        t.write_all(head.as_bytes()).unwrap();
        s
    };
    let mut held = vec![stalled(), stalled()];
    let csv = || {
        let head = format!("GET /api/samples.csv?seconds=1 HTTP/1.1\r\nHost: {own}");
        request(port, &head, "").0
    };
    wait_until("both downloads holding their slots", || csv() == 503);
    assert!(status()["refused"]["downloads"].as_u64().unwrap() >= 1);
    drop(held.pop());
    wait_until("a slot back once a stalled client left", || csv() == 200);
    drop(held);
    stop(m);
    stop(d);
}
