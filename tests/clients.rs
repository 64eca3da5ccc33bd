//! The client kit's C header against the daemon's own layouts: a C11 program generated from
//! `rig-sim ipc layout --json` asserts every struct's size and alignment and every field's
//! offset, size and element type (`_Generic`) against clients/c/rig_sim.h, and checks the
//! type-name strings; `cc -std=c11 -Wall -Werror` compiles it and the program runs. And
//! librigsim (clients/c/librigsim, declared in clients/c/rigsim.h) linked into a C program
//! that reads, commands and asks a real daemon.

mod common;

use common::{RIG_SIM, output};
use serde_json::Value;
use std::fmt::Write;
use std::path::Path;
use std::process::Command;

fn c_scalar(ty: &str) -> Option<&'static str> {
    Some(match ty {
        "u8" => "uint8_t",
        "u32" => "uint32_t",
        "i32" => "int32_t",
        "u64" => "uint64_t",
        "f64" => "double",
        _ => return None,
    })
}

/// The macro the header names each service payload's iceoryx2 type name with.
fn type_name_macro(name: &str) -> Option<&'static str> {
    Some(match name {
        "StateSample" => "RIG_SIM_STATE_SAMPLE_TYPE_NAME",
        "CommandMessage" => "RIG_SIM_COMMAND_TYPE_NAME",
        "ControlRequest" => "RIG_SIM_CONTROL_REQUEST_TYPE_NAME",
        "ControlResponse" => "RIG_SIM_CONTROL_RESPONSE_TYPE_NAME",
        "StatsMessage" => "RIG_SIM_STATS_TYPE_NAME",
        "RxStatsMessage" => "RIG_SIM_RX_STATS_TYPE_NAME",
        _ => return None,
    })
}

fn checks(layouts: &Value) -> String {
    let mut c = String::from(
        "#include \"rig_sim.h\"\n#include <stdio.h>\n#include <string.h>\n\n\
         _Static_assert(RIG_SIM_LAYOUT_VERSION == ",
    );
    writeln!(c, "{}, \"layout version\");", layouts["layout_version"]).unwrap();
    let mut names = String::new();
    for t in layouts["types"].as_array().unwrap() {
        let name = t["name"].as_str().unwrap();
        let s = format!("RigSim{name}");
        writeln!(
            c,
            "_Static_assert(sizeof({s}) == {}, \"{s} size\");",
            t["size"]
        )
        .unwrap();
        writeln!(
            c,
            "_Static_assert(_Alignof({s}) == {}, \"{s} align\");",
            t["align"]
        )
        .unwrap();
        for f in t["fields"].as_array().unwrap() {
            let (field, ty) = (f["name"].as_str().unwrap(), f["type"].as_str().unwrap());
            let at = format!("{s}.{field}");
            writeln!(
                c,
                "_Static_assert(offsetof({s}, {field}) == {}, \"{at} offset\");",
                f["offset"]
            )
            .unwrap();
            writeln!(
                c,
                "_Static_assert(sizeof((({s} *)0)->{field}) == {}, \"{at} size\");",
                f["size"]
            )
            .unwrap();
            let element = c_scalar(ty).map_or(format!("RigSim{ty}"), str::to_string);
            let expr = match f["count"].as_u64().unwrap() {
                1 => format!("(({s} *)0)->{field}"),
                _ => format!("(({s} *)0)->{field}[0]"),
            };
            writeln!(
                c,
                "_Static_assert(_Generic({expr}, {element}: 1, default: 0), \"{at} is {element}\");"
            )
            .unwrap();
        }
        if let Some(m) = type_name_macro(name) {
            writeln!(
                names,
                "    if (strcmp({m}, {}) != 0) {{ puts(\"{m}\"); bad++; }}",
                t["type_name"]
            )
            .unwrap();
        }
    }
    // The constants: flag bits, command kinds, statuses.
    for (field, prefix) in [
        ("StateSample.flags", "RIG_SIM_FLAG_"),
        ("CommandMessage.kind", "RIG_SIM_CMD_"),
        ("ControlResponse.status", "RIG_SIM_CONTROL_"),
        ("StatsMessage.flags", "RIG_SIM_STATS_"),
        ("RxMessageStats.flags", "RIG_SIM_RX_"),
        ("ReactionStats.flags", "RIG_SIM_RX_"),
    ] {
        let values = layouts["constants"][field].as_array().expect(field);
        assert!(!values.is_empty(), "{field}");
        for pair in values {
            let (name, value) = (pair[0].as_str().unwrap(), &pair[1]);
            writeln!(
                c,
                "_Static_assert({prefix}{name} == {value}u, \"{field} {name}\");"
            )
            .unwrap();
        }
    }
    c + "\nint main(void) {\n    int bad = 0;\n" + &names + "    return bad;\n}\n"
}

#[test]
fn the_c_header_matches_the_daemons_layouts() {
    let out = output(RIG_SIM, &["ipc", "layout", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let layouts: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(layouts["types"].as_array().unwrap().len(), 12);
    let dir = std::env::temp_dir().join(format!("rig-sim-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("layout_check.c");
    std::fs::write(&source, checks(&layouts)).unwrap();
    let exe = dir.join("layout_check");
    let header_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("clients/c");
    let cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(&header_dir)
        .arg(&source)
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("a C compiler (cc) is installed");
    assert!(
        cc.status.success(),
        "clients/c/rig_sim.h disagrees with `rig-sim ipc layout`:\n{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    assert!(
        run.status.success(),
        "type names differ: {}",
        String::from_utf8_lossy(&run.stdout)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_layout_table_names_every_payload() {
    let out = output(RIG_SIM, &["ipc", "layout"]);
    let text = String::from_utf8(out.stdout).unwrap();
    for type_name in [
        "RigSimStateSampleV1",
        "RigSimCommandV1",
        "RigSimControlRequestV1",
        "RigSimControlResponseV1",
        "RigSimStatsV1",
        "RigSimRxStatsV1",
    ] {
        assert!(text.contains(type_name), "{type_name} missing:\n{text}");
    }
    assert!(text.contains("rig-sim/<instance>/stats"));
    assert!(text.contains("rig-sim/<instance>/rx"));
}

/// The directory of the build's binaries and libraries (target/release), from this test's
/// own path (target/release/deps/clients-...).
fn build_dir() -> std::path::PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

/// clients/c/examples/`example`, compiled by `cc -std=c11 -Wall -Wextra -Werror -pedantic`
/// (with `extra`) and linked to librigsim.so of the build, into `exe`.
fn link_example(example: &str, exe: &Path, extra: &[&str]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(root.join("clients/c"))
        .arg(root.join("clients/c/examples").join(example))
        .args(extra)
        .arg("-L")
        .arg(build_dir())
        .arg("-lrigsim")
        .arg(format!("-Wl,-rpath,{}", build_dir().display()))
        .arg("-o")
        .arg(exe)
        .output()
        .expect("a C compiler (cc) is installed");
    assert!(
        cc.status.success(),
        "{example}: {}",
        String::from_utf8_lossy(&cc.stderr)
    );
}

/// clients/c/examples/receive.c, compiled with `cc` against librigsim (the shared library,
/// as a DAQ program links it) and run against a real daemon: 3000 samples read in batches
/// with no gap, the control service's status answered, a speed command applied (a sample
/// shows the setpoint), statistics read, a request outside its range answered "not
/// understood" (RIG_SIM_CONTROL_BAD_REQUEST, as rigsim.h says).
#[test]
fn a_c_program_receives_and_commands_through_librigsim() {
    let lib = build_dir().join("librigsim.so");
    assert!(
        lib.exists(),
        "{} is missing: `cargo build --release -p librigsim` (tests/run.sh does)",
        lib.display()
    );
    let dir = common::temp("c-program");
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("receive");
    link_example("receive.c", &exe, &[]);
    let instance = common::instance("c-program");
    // The program starts first: rigsim_open waits (up to 30 s) for the daemon to come up.
    let program = Command::new(&exe)
        .args([&instance, "3000", "1.25"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut daemon = common::lockstep(&instance, "1", "30", &[])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let rest = common::until_ready(&mut daemon);
    let out = program.wait_with_output().unwrap();
    let _ = daemon.kill();
    let _ = daemon.wait();
    let _ = rest.join();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let get = |key: &str| -> u64 {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key} ")))
            .unwrap_or_else(|| panic!("no {key} in\n{text}"))
            .parse()
            .unwrap()
    };
    assert_eq!(get("layout_version"), 1);
    assert_eq!(get("received"), 3000);
    assert_eq!(get("gaps"), 0);
    assert_eq!(get("last") - get("first"), 2999);
    assert_eq!(get("ctl_status"), 0);
    assert_eq!(get("setpoint_seen"), 1);
    assert!(get("stats_commands_applied") >= 1, "{text}");
    assert_eq!(get("rejected_status"), 2);
}

/// The headers are valid C11 and C++11 to C++20: rig_sim.h and rigsim.h, and both examples,
/// compiled by `cc` and `c++` with -Wall -Wextra -Werror -pedantic.
#[test]
fn the_headers_and_examples_compile_as_c_and_cpp() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = common::temp("c-cpp");
    std::fs::create_dir_all(&dir).unwrap();
    let include = dir.join("include.c");
    std::fs::write(
        &include,
        "#include \"rig_sim.h\"\n#include \"rigsim.h\"\nint main(void) { return (int)sizeof(RigSimStateSample) - 144; }\n",
    )
    .unwrap();
    let compilers: [(&str, &[&str]); 6] = [
        ("cc", &["-std=c11"]),
        ("c++", &["-x", "c++", "-std=c++11"]),
        ("c++", &["-x", "c++", "-std=c++14"]),
        ("c++", &["-x", "c++", "-std=c++17"]),
        ("c++", &["-x", "c++", "-std=gnu++17"]),
        ("c++", &["-x", "c++", "-std=c++20"]),
    ];
    for (compiler, flags) in compilers {
        let cpp_wrapper = dir.join("wrapper.c");
        // clients/c/README.md's C++ wrapper for iceoryx2's C++ binding, as the README shows it.
        std::fs::write(
            &cpp_wrapper,
            "#include \"rig_sim.h\"\n#ifdef __cplusplus\nstruct StateSample : RigSimStateSample {\n    static constexpr const char* IOX2_TYPE_NAME = RIG_SIM_STATE_SAMPLE_TYPE_NAME;\n};\nstatic_assert(sizeof(StateSample) == sizeof(RigSimStateSample), \"same layout\");\n#endif\nint main(void) { return 0; }\n",
        )
        .unwrap();
        for source in [
            include.clone(),
            cpp_wrapper,
            root.join("clients/c/examples/receive.c"),
            root.join("clients/c/examples/threads.c"),
        ] {
            let out = Command::new(compiler)
                .args(flags)
                .args(["-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "-I"])
                .arg(root.join("clients/c"))
                .arg(&source)
                .arg("-o")
                .arg(dir.join("out.o"))
                .output()
                .unwrap_or_else(|e| panic!("{compiler}: {e} (gcc and g++ are installed)"));
            assert!(
                out.status.success(),
                "{compiler} {flags:?} {}: {}",
                source.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

/// One handle, four threads, then misuse on purpose, under valgrind (clients/c/examples/
/// threads.c against a real daemon): the threads' calls take turns and all succeed; every call
/// after close, a second close and a foreign pointer answer RIGSIM_E_CLOSED; an old token
/// does not reach the handle opened after it; valgrind finds no invalid access (the earlier
/// library read freed memory after close and aborted on a second close).
#[test]
fn misused_handles_answer_closed_and_valgrind_finds_nothing() {
    let lib = build_dir().join("librigsim.so");
    assert!(lib.exists(), "{} is missing", lib.display());
    let dir = common::temp("c-threads");
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("threads");
    link_example("threads.c", &exe, &["-g", "-lpthread"]);
    let instance = common::instance("c-threads");
    let mut daemon = common::lockstep(&instance, "1", "120", &[])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let rest = common::until_ready(&mut daemon);
    let out = Command::new("valgrind")
        .args(["--error-exitcode=9", "--leak-check=no", "-q"])
        .arg(&exe)
        .arg(&instance)
        .output()
        .expect("valgrind is installed (tests/run.sh installs it)");
    let _ = daemon.kill();
    let _ = daemon.wait();
    let _ = rest.join();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let errors = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        out.status.success(),
        "exit {:?}\n{text}\n{errors}",
        out.status
    );
    let get = |key: &str| -> i64 {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key} ")))
            .unwrap_or_else(|| panic!("no {key} in\n{text}"))
            .parse()
            .unwrap()
    };
    const OK: i64 = 0;
    const ARGUMENT: i64 = -1;
    const CLOSED: i64 = -5;
    assert_eq!(get("latest"), OK);
    assert_eq!(get("thread_failures"), 0, "{errors}");
    assert_eq!(get("rx_without_service"), -2, "RIGSIM_E_NO_DAEMON: {text}");
    assert_eq!(get("rx_names_service"), 1);
    assert_eq!(get("null_handle"), ARGUMENT);
    assert_eq!(get("counts_null"), OK);
    assert_eq!(get("last_error_after_success"), 0);
    assert_eq!(get("receive_null_out"), ARGUMENT);
    assert_eq!(get("close"), OK);
    for key in [
        "receive_after_close",
        "counts_after_close",
        "latest_after_close",
        "command_after_close",
        "close_again",
        "foreign_receive",
        "foreign_close",
        "old_token_after_reopen",
    ] {
        assert_eq!(get(key), CLOSED, "{key}: {text}");
    }
    assert_eq!(get("last_error_names_it"), 1);
    assert_eq!(get("reopen"), OK);
    assert_eq!(get("new_token"), OK);
    assert_eq!(get("close_new"), OK);
    assert_eq!(get("close_null"), OK);
}

/// Without a daemon, opening waits its timeout and then names the instance.
#[test]
fn librigsim_without_a_daemon_is_a_clear_error() {
    let lib = build_dir().join("librigsim.so");
    assert!(lib.exists(), "{} is missing", lib.display());
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = common::temp("c-nodaemon");
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("open.c");
    std::fs::write(
        &source,
        "#include <stdio.h>\n#include \"rigsim.h\"\nint main(void) {\n    RigSimHandle *h = NULL;\n    int s = rigsim_open(\"nobody-here-c\", 0.2, &h);\n    printf(\"%s %s\\n\", rigsim_status_name(s), rigsim_last_error());\n    int a = rigsim_open(\"a b\", 0.2, &h);\n    printf(\"%s %s\\n\", rigsim_status_name(a), rigsim_last_error());\n    rigsim_close(NULL);\n    return 0;\n}\n",
    )
    .unwrap();
    let exe = dir.join("open");
    let cc = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(root.join("clients/c"))
        .arg(&source)
        .arg("-L")
        .arg(build_dir())
        .arg("-lrigsim")
        .arg(format!("-Wl,-rpath,{}", build_dir().display()))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "RIGSIM_E_NO_DAEMON no rig-sim daemon with instance `nobody-here-c` is running"
        ),
        "{text}"
    );
    assert!(
        text.contains("RIGSIM_E_ARGUMENT invalid instance name \"a b\""),
        "{text}"
    );
}
