//! rig-sim's plant and sensors as an FMI 3.0 co-simulation FMU: the `fmi3*` C functions of the
//! standard's `fmi3Functions.h`, over [`rig_sim::fmu::FmuPlant`] (the daemon's own rig).
//! `rig-sim fmu build` puts this library into `rig_sim.fmu` as
//! `binaries/x86_64-linux/rig_sim.so`, beside the model description and the config it reads
//! from `resources/config.toml` (docs/fmu.md).
//!
//! Co-simulation only: Model Exchange and Scheduled Execution are not offered (the model
//! description says so) and their functions answer fmi3Error. Every function checks its
//! instance, its state and its values, and answers fmi3Error with a log message rather than
//! panic; a panic that still happened is caught at the boundary and answered fmi3Fatal.

// The FMI names are the standard's.
#![allow(non_snake_case)]
// Every entry point checks its pointers before it reads them (`null`s refused); the importer
// owns the arrays for the length it passes, as the standard requires.
#![allow(clippy::missing_safety_doc)]

mod instance;

use instance::{Instance, LogMessage, Phase, Status, log_to};
use rig_sim::config::RigConfig;
use rig_sim::ffi::handles::{Table, lock};
use rig_sim::fmu::description::instantiation_token;
use std::ffi::{CStr, c_char, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

type Fmi3Instance = *mut c_void;
type ValueReference = u32;

/// The standard's version string.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// The live instances. What fmi3InstantiateCoSimulation returns is a token into this table,
/// never a pointer into memory ([`rig_sim::ffi::handles`]): an instance freed already (or
/// freed twice) and a pointer this library never returned are answered fmi3Error with a line
/// on standard error (there is no instance whose logger could take it), never a crash. Calls
/// on one instance take turns on its lock.
static INSTANCES: Table<Instance> = Table::new();

/// The line for a call on something that is not a live instance.
fn not_an_instance(call: &str, instance: Fmi3Instance) {
    eprintln!(
        "rig_sim FMU: {call}: {instance:p} is not a live instance of this library (freed already, or never returned by fmi3InstantiateCoSimulation)"
    );
}

/// Runs `f` on the instance behind `instance`; a null instance is fmi3Fatal, one that is not
/// live fmi3Error, a panic fmi3Fatal.
fn with(instance: Fmi3Instance, f: impl FnOnce(&mut Instance) -> Status) -> Status {
    if instance.is_null() {
        return Status::Fatal;
    }
    let Some(object) = INSTANCES.get(instance as usize) else {
        not_an_instance("call", instance);
        return Status::Error;
    };
    let mut guard = lock(&object);
    let inst = &mut *guard;
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(status) => status,
        Err(_) => {
            inst.log(
                Status::Fatal,
                "internal error (a panic); the instance is unusable",
            );
            Status::Fatal
        }
    }
}

/// A C string, or None for null or not UTF-8.
unsafe fn text(s: *const c_char) -> Option<String> {
    if s.is_null() {
        return None;
    }
    // SAFETY: the importer passes NUL-terminated strings (the standard's fmi3String).
    unsafe { CStr::from_ptr(s) }
        .to_str()
        .ok()
        .map(str::to_owned)
}

/// The importer's arrays as slices (empty for a zero length, whatever the pointer).
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    // SAFETY: non-null and of length `n`, as the standard requires of the caller.
    (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    // SAFETY: as `slice`, and the importer's array is ours to write for the call.
    (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts_mut(p, n) })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const ValueReference,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _intermediate_update: *const c_void,
) -> Fmi3Instance {
    let fail = |message: String| {
        log_to(
            log_message,
            instance_environment,
            Status::Error,
            "logStatusError",
            &message,
        );
        std::ptr::null_mut()
    };
    let result = catch_unwind(|| {
        // SAFETY: the importer's strings, NUL-terminated or null.
        let name = unsafe { text(instance_name) }.unwrap_or_else(|| "rig_sim".into());
        let Some(resources) = (unsafe { text(resource_path) }) else {
            return fail(format!(
                "{name}: no resource path: the FMU's resources/config.toml cannot be found"
            ));
        };
        if event_mode_used {
            return fail(format!(
                "{name}: event mode: this FMU has none (hasEventMode=false)"
            ));
        }
        let path = Path::new(&resources).join("config.toml");
        let config_text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => return fail(format!("{name}: cannot read {}: {e}", path.display())),
        };
        let expected = instantiation_token(&config_text);
        match unsafe { text(token) } {
            Some(t) if t == expected => {}
            other => {
                return fail(format!(
                    "{name}: instantiation token {:?} is not this library's {expected:?} for {}: the model description and the library or its config are of different builds",
                    other.unwrap_or_default(),
                    path.display()
                ));
            }
        }
        let config = match RigConfig::parse(&config_text, &path) {
            Ok(c) => c,
            Err(e) => return fail(format!("{name}: {e}")),
        };
        match Instance::new(
            name.clone(),
            config,
            instance_environment,
            log_message,
            logging_on,
        ) {
            Ok(inst) => {
                let tick = inst.plant.tick();
                inst.log(
                    Status::Ok,
                    &format!(
                        "instantiated from {}: tick {} s, {} RK4 substeps",
                        path.display(),
                        tick.step_s,
                        tick.substeps
                    ),
                );
                INSTANCES.insert(inst) as Fmi3Instance
            }
            Err(e) => fail(format!("{name}: {e}")),
        }
    });
    result.unwrap_or_else(|_| fail("rig_sim: internal error (a panic) while instantiating".into()))
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: Fmi3Instance) {
    if instance.is_null() {
        return;
    }
    match INSTANCES.remove(instance as usize) {
        // Dropped once the table's and any running call's hold on it are gone.
        Some(object) => drop(lock(&object)),
        None => not_an_instance("fmi3FreeInstance", instance),
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    with(instance, |inst| {
        inst.set_logging(logging_on);
        Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    with(instance, |inst| {
        if inst.phase != Phase::Instantiated {
            return inst.refuse("fmi3EnterInitializationMode: only after instantiation or reset");
        }
        if !start_time.is_finite() {
            return inst.refuse(&format!("start time {start_time}: must be finite"));
        }
        inst.time_s = start_time;
        inst.phase = Phase::Initialization;
        Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: Fmi3Instance) -> Status {
    with(instance, |inst| {
        if inst.phase != Phase::Initialization {
            return inst.refuse("fmi3ExitInitializationMode: not in initialization mode");
        }
        if let Err(e) = inst.plant.start() {
            return inst.refuse(&e);
        }
        inst.phase = Phase::Step;
        Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: Fmi3Instance) -> Status {
    with(instance, |inst| match inst.phase {
        Phase::Step => Status::Ok,
        _ => inst.refuse("fmi3EnterStepMode: this FMU has no event mode"),
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: Fmi3Instance) -> Status {
    with(instance, |inst| {
        if inst.phase != Phase::Step {
            return inst.refuse("fmi3Terminate: only in step mode");
        }
        inst.phase = Phase::Terminated;
        Status::Ok
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: Fmi3Instance) -> Status {
    with(instance, |inst| match inst.reset() {
        Ok(()) => Status::Ok,
        Err(e) => inst.refuse(&e),
    })
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    with(instance, |inst| {
        if inst.phase != Phase::Step {
            return inst.refuse("fmi3DoStep: not in step mode");
        }
        let t = current_communication_point;
        if !t.is_finite() {
            return inst.refuse(&format!(
                "fmi3DoStep: communication point {t}: must be finite"
            ));
        }
        let outcome = inst.plant.step(communication_step_size);
        let status = match outcome {
            Ok(None) => Status::Ok,
            Ok(Some(refused)) => {
                inst.log(Status::Warning, &format!("at t = {t} s: {refused}"));
                Status::Warning
            }
            Err(e) => return inst.refuse(&format!("fmi3DoStep at t = {t} s: {e}")),
        };
        inst.time_s = t + communication_step_size;
        // SAFETY: the importer's out-parameters, each checked for null.
        unsafe {
            for flag in [event_handling_needed, terminate_simulation, early_return] {
                if !flag.is_null() {
                    *flag = false;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = inst.time_s;
            }
        }
        status
    })
}

/// Gets or sets `n` values of one type, value reference by value reference; the first refusal
/// is logged and answered fmi3Error.
fn each<T>(
    instance: Fmi3Instance,
    vrs: *const ValueReference,
    n_vrs: usize,
    n_values: usize,
    what: &str,
    f: impl Fn(&mut Instance, u32, usize) -> Result<(), String>,
    _marker: std::marker::PhantomData<T>,
) -> Status {
    with(instance, |inst| {
        // SAFETY: the importer's array of n_vrs references.
        let Some(vrs) = (unsafe { slice(vrs, n_vrs) }) else {
            return inst.refuse(&format!("{what}: null value references"));
        };
        if n_values != vrs.len() {
            return inst.refuse(&format!(
                "{what}: {n_values} values for {} value references: this FMU has no arrays",
                vrs.len()
            ));
        }
        for (i, &vr) in vrs.iter().enumerate() {
            if let Err(e) = f(inst, vr, i) {
                return inst.refuse(&format!("{what}: {e}"));
            }
        }
        Status::Ok
    })
}

macro_rules! getter {
    ($name:ident, $t:ty, $method:ident) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: Fmi3Instance,
            vrs: *const ValueReference,
            n_vrs: usize,
            values: *mut $t,
            n_values: usize,
        ) -> Status {
            // SAFETY: the importer's array of n_values values, ours to write for the call.
            let Some(out) = (unsafe { slice_mut(values, n_values) }) else {
                return with(instance, |inst| {
                    inst.refuse(concat!(stringify!($name), ": null values"))
                });
            };
            let out = std::cell::RefCell::new(out);
            each::<$t>(
                instance,
                vrs,
                n_vrs,
                n_values,
                stringify!($name),
                |inst, vr, i| {
                    out.borrow_mut()[i] = inst.$method(vr)?;
                    Ok(())
                },
                std::marker::PhantomData,
            )
        }
    };
}

macro_rules! setter {
    ($name:ident, $t:ty, $method:ident) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: Fmi3Instance,
            vrs: *const ValueReference,
            n_vrs: usize,
            values: *const $t,
            n_values: usize,
        ) -> Status {
            // SAFETY: the importer's array of n_values values.
            let Some(input) = (unsafe { slice(values, n_values) }) else {
                return with(instance, |inst| {
                    inst.refuse(concat!(stringify!($name), ": null values"))
                });
            };
            each::<$t>(
                instance,
                vrs,
                n_vrs,
                n_values,
                stringify!($name),
                |inst, vr, i| inst.$method(vr, input[i]),
                std::marker::PhantomData,
            )
        }
    };
}

getter!(fmi3GetFloat64, f64, get_f64);
setter!(fmi3SetFloat64, f64, set_f64);
getter!(fmi3GetBoolean, bool, get_bool);
// Read as bytes: any non-zero byte is true (a C caller's bool need not be 0 or 1).
setter!(fmi3SetBoolean, u8, set_bool_byte);
getter!(fmi3GetUInt32, u32, get_u32);

/// Types this FMU has no variable of: any reference is refused (none is valid), an empty list
/// is answered fmi3OK.
macro_rules! no_variables {
    ($($name:ident($t:ty);)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            instance: Fmi3Instance,
            vrs: *const ValueReference,
            n_vrs: usize,
            _values: $t,
            n_values: usize,
        ) -> Status {
            each::<$t>(
                instance,
                vrs,
                n_vrs,
                n_values,
                stringify!($name),
                |_, vr, _| Err(format!("value reference {vr}: this FMU has no variable of this type")),
                std::marker::PhantomData,
            )
        }
    )*};
}

no_variables! {
    fmi3GetFloat32(*mut f32);
    fmi3GetInt8(*mut i8);
    fmi3GetUInt8(*mut u8);
    fmi3GetInt16(*mut i16);
    fmi3GetUInt16(*mut u16);
    fmi3GetInt32(*mut i32);
    fmi3GetInt64(*mut i64);
    fmi3GetUInt64(*mut u64);
    fmi3GetString(*mut *const c_char);
    fmi3SetFloat32(*const f32);
    fmi3SetInt8(*const i8);
    fmi3SetUInt8(*const u8);
    fmi3SetInt16(*const i16);
    fmi3SetUInt16(*const u16);
    fmi3SetInt32(*const i32);
    fmi3SetUInt32(*const u32);
    fmi3SetInt64(*const i64);
    fmi3SetUInt64(*const u64);
    fmi3SetString(*const *const c_char);
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: Fmi3Instance,
    vrs: *const ValueReference,
    n_vrs: usize,
    _value_sizes: *mut usize,
    _values: *mut *const u8,
    n_values: usize,
) -> Status {
    no_binary(instance, vrs, n_vrs, n_values, "fmi3GetBinary")
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: Fmi3Instance,
    vrs: *const ValueReference,
    n_vrs: usize,
    _value_sizes: *const usize,
    _values: *const *const u8,
    n_values: usize,
) -> Status {
    no_binary(instance, vrs, n_vrs, n_values, "fmi3SetBinary")
}

fn no_binary(
    instance: Fmi3Instance,
    vrs: *const ValueReference,
    n_vrs: usize,
    n_values: usize,
    what: &str,
) -> Status {
    each::<u8>(
        instance,
        vrs,
        n_vrs,
        n_values,
        what,
        |_, vr, _| {
            Err(format!(
                "value reference {vr}: this FMU has no Binary variable"
            ))
        },
        std::marker::PhantomData,
    )
}

/// What the model description says this FMU does not offer: answered fmi3Error, logged.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $t:ty),*);)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: Fmi3Instance $(, $arg: $t)*) -> Status {
            $(let _ = $arg;)*
            with(instance, |inst| inst.refuse(concat!(
                stringify!($name),
                ": not offered by this FMU (co-simulation without events, FMU state, derivatives or clocks)"
            )))
        }
    )*};
}

unsupported! {
    fmi3EnterEventMode();
    fmi3GetClock(vrs: *const ValueReference, n: usize, values: *mut bool);
    fmi3SetClock(vrs: *const ValueReference, n: usize, values: *const bool);
    fmi3GetNumberOfVariableDependencies(vr: ValueReference, n: *mut usize);
    fmi3GetVariableDependencies(dependent: ValueReference, element_indices_of_dependent: *mut usize, independents: *mut ValueReference, element_indices_of_independents: *mut usize, dependency_kinds: *mut i32, n: usize);
    fmi3GetFMUState(state: *mut *mut c_void);
    fmi3SetFMUState(state: *mut c_void);
    fmi3FreeFMUState(state: *mut *mut c_void);
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize);
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize);
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void);
    fmi3GetDirectionalDerivative(unknowns: *const ValueReference, n_unknowns: usize, knowns: *const ValueReference, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize);
    fmi3GetAdjointDerivative(unknowns: *const ValueReference, n_unknowns: usize, knowns: *const ValueReference, n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(vrs: *const ValueReference, n: usize, intervals: *mut f64, qualifiers: *mut i32);
    fmi3GetIntervalFraction(vrs: *const ValueReference, n: usize, counters: *mut u64, resolutions: *mut u64, qualifiers: *mut i32);
    fmi3GetShiftDecimal(vrs: *const ValueReference, n: usize, shifts: *mut f64);
    fmi3GetShiftFraction(vrs: *const ValueReference, n: usize, counters: *mut u64, resolutions: *mut u64);
    fmi3SetIntervalDecimal(vrs: *const ValueReference, n: usize, intervals: *const f64);
    fmi3SetIntervalFraction(vrs: *const ValueReference, n: usize, counters: *const u64, resolutions: *const u64);
    fmi3SetShiftDecimal(vrs: *const ValueReference, n: usize, shifts: *const f64);
    fmi3SetShiftFraction(vrs: *const ValueReference, n: usize, counters: *const u64, resolutions: *const u64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(discrete_states_need_update: *mut bool, terminate_simulation: *mut bool, nominals_changed: *mut bool, values_changed: *mut bool, next_event_time_defined: *mut bool, next_event_time: *mut f64);
    fmi3GetOutputDerivatives(vrs: *const ValueReference, n: usize, orders: *const i32, values: *mut f64, n_values: usize);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(no_set_prior: bool, enter_event_mode: *mut bool, terminate_simulation: *mut bool);
    fmi3SetTime(time: f64);
    fmi3SetContinuousStates(x: *const f64, n: usize);
    fmi3GetContinuousStateDerivatives(derivatives: *mut f64, n: usize);
    fmi3GetEventIndicators(indicators: *mut f64, n: usize);
    fmi3GetContinuousStates(x: *mut f64, n: usize);
    fmi3GetNominalsOfContinuousStates(nominals: *mut f64, n: usize);
    fmi3GetNumberOfEventIndicators(n: *mut usize);
    fmi3GetNumberOfContinuousStates(n: *mut usize);
    fmi3ActivateModelPartition(clock_reference: ValueReference, activation_time: f64);
}

/// Model Exchange is not offered: no instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
) -> Fmi3Instance {
    log_to(
        log_message,
        instance_environment,
        Status::Error,
        "logStatusError",
        "rig_sim: Model Exchange: not offered (co-simulation only)",
    );
    std::ptr::null_mut()
}

/// Scheduled Execution is not offered: no instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> Fmi3Instance {
    log_to(
        log_message,
        instance_environment,
        Status::Error,
        "logStatusError",
        "rig_sim: Scheduled Execution: not offered (co-simulation only)",
    );
    std::ptr::null_mut()
}
