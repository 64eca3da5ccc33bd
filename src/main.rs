//! The `rig-sim` executable: see `rig_sim::cli`.

fn main() -> std::process::ExitCode {
    rig_sim::cli::main()
}
