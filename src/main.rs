//! The `rig-sim` executable: see `rig_sim::cli`.

/// The real-time loop thread allocates from its own pool; every other thread from the system
/// allocator (`rig_sim::os::rt_alloc`).
#[global_allocator]
static ALLOCATOR: rig_sim::os::rt_alloc::RtAllocator = rig_sim::os::rt_alloc::RtAllocator::system();

fn main() -> std::process::ExitCode {
    rig_sim::cli::main()
}
