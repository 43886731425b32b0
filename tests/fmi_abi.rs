//! The FMU's C ABI, exercised as a master would: the shared library built
//! by cargo (`target/<profile>/libhydrostat_fmu.so`) is loaded with
//! libloading and driven through its 34 `fmi2…` functions, with the
//! resources of the tentacle model in a temporary folder whose path has
//! spaces (passed as a percent-encoded `file:///` URI).

use hydrostat_fmu::fmi::state_machine::{Function, MachineState};
use hydrostat_fmu::fmi::types::Fmi2CallbackFunctions;
use hydrostat_fmu::fmi::variables::{
    VR_ACTIVATION_BASE, VR_EXCITATION_BASE, VR_MARKER_BASE, VR_QP_STATUS, VR_TARGET_BASE,
    VR_TRACKING_ERROR,
};
use hydrostat_fmu::fmi::{Exciters, FmuConfig, FmuDefinition};
use libloading::Library;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::ptr::{null, null_mut};
use std::sync::{Mutex, OnceLock};

const OK: i32 = 0;
const WARNING: i32 = 1;
const DISCARD: i32 = 2;
const ERROR: i32 = 3;

type Comp = *mut c_void;
type State = *mut c_void;
type Vr = u32;

// ----- the library ------------------------------------------------------

type FInstantiate = unsafe extern "C" fn(
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const Fmi2CallbackFunctions,
    c_int,
    c_int,
) -> Comp;
type FComp = unsafe extern "C" fn(Comp) -> c_int;
type FGetReal = unsafe extern "C" fn(Comp, *const Vr, usize, *mut f64) -> c_int;
type FSetReal = unsafe extern "C" fn(Comp, *const Vr, usize, *const f64) -> c_int;
type FGetInt = unsafe extern "C" fn(Comp, *const Vr, usize, *mut c_int) -> c_int;
type FSetInt = unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int) -> c_int;
type FGetStr = unsafe extern "C" fn(Comp, *const Vr, usize, *mut *const c_char) -> c_int;
type FSetStr = unsafe extern "C" fn(Comp, *const Vr, usize, *const *const c_char) -> c_int;

#[allow(dead_code)]
struct Api {
    lib: Library,
    get_types_platform: unsafe extern "C" fn() -> *const c_char,
    get_version: unsafe extern "C" fn() -> *const c_char,
    set_debug_logging: unsafe extern "C" fn(Comp, c_int, usize, *const *const c_char) -> c_int,
    instantiate: FInstantiate,
    free_instance: unsafe extern "C" fn(Comp),
    setup_experiment: unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    enter_initialization_mode: FComp,
    exit_initialization_mode: FComp,
    terminate: FComp,
    reset: FComp,
    get_real: FGetReal,
    get_integer: FGetInt,
    get_boolean: FGetInt,
    get_string: FGetStr,
    set_real: FSetReal,
    set_integer: FSetInt,
    set_boolean: FSetInt,
    set_string: FSetStr,
    get_fmu_state: unsafe extern "C" fn(Comp, *mut State) -> c_int,
    set_fmu_state: unsafe extern "C" fn(Comp, State) -> c_int,
    free_fmu_state: unsafe extern "C" fn(Comp, *mut State) -> c_int,
    serialized_fmu_state_size: unsafe extern "C" fn(Comp, State, *mut usize) -> c_int,
    serialize_fmu_state: unsafe extern "C" fn(Comp, State, *mut c_char, usize) -> c_int,
    de_serialize_fmu_state: unsafe extern "C" fn(Comp, *const c_char, usize, *mut State) -> c_int,
    get_directional_derivative: unsafe extern "C" fn(
        Comp,
        *const Vr,
        usize,
        *const Vr,
        usize,
        *const f64,
        *mut f64,
    ) -> c_int,
    set_real_input_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *const f64) -> c_int,
    get_real_output_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *mut f64) -> c_int,
    do_step: unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int,
    cancel_step: FComp,
    get_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    get_real_status: unsafe extern "C" fn(Comp, c_int, *mut f64) -> c_int,
    get_integer_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    get_boolean_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    get_string_status: unsafe extern "C" fn(Comp, c_int, *mut *const c_char) -> c_int,
}

/// The cdylib cargo built for this test run: `target/<profile>/deps/`
/// beside this test executable (cargo test does not copy it up to
/// `target/<profile>/`, where an older `cargo build` may have left one).
fn library_path() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let deps = exe.parent().expect("target/<profile>/deps/<test>");
    let name = format!(
        "{}hydrostat_fmu{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let p = deps.join(&name);
    assert!(
        p.is_file(),
        "{} is missing: cargo builds the cdylib with the tests",
        p.display()
    );
    p
}

fn api() -> &'static Api {
    static API: OnceLock<Api> = OnceLock::new();
    API.get_or_init(|| unsafe {
        let lib = Library::new(library_path()).expect("load the FMU library");
        macro_rules! sym {
            ($name:literal) => {
                *lib.get(concat!($name, "\0").as_bytes()).expect($name)
            };
        }
        Api {
            get_types_platform: sym!("fmi2GetTypesPlatform"),
            get_version: sym!("fmi2GetVersion"),
            set_debug_logging: sym!("fmi2SetDebugLogging"),
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
            terminate: sym!("fmi2Terminate"),
            reset: sym!("fmi2Reset"),
            get_real: sym!("fmi2GetReal"),
            get_integer: sym!("fmi2GetInteger"),
            get_boolean: sym!("fmi2GetBoolean"),
            get_string: sym!("fmi2GetString"),
            set_real: sym!("fmi2SetReal"),
            set_integer: sym!("fmi2SetInteger"),
            set_boolean: sym!("fmi2SetBoolean"),
            set_string: sym!("fmi2SetString"),
            get_fmu_state: sym!("fmi2GetFMUstate"),
            set_fmu_state: sym!("fmi2SetFMUstate"),
            free_fmu_state: sym!("fmi2FreeFMUstate"),
            serialized_fmu_state_size: sym!("fmi2SerializedFMUstateSize"),
            serialize_fmu_state: sym!("fmi2SerializeFMUstate"),
            de_serialize_fmu_state: sym!("fmi2DeSerializeFMUstate"),
            get_directional_derivative: sym!("fmi2GetDirectionalDerivative"),
            set_real_input_derivatives: sym!("fmi2SetRealInputDerivatives"),
            get_real_output_derivatives: sym!("fmi2GetRealOutputDerivatives"),
            do_step: sym!("fmi2DoStep"),
            cancel_step: sym!("fmi2CancelStep"),
            get_status: sym!("fmi2GetStatus"),
            get_real_status: sym!("fmi2GetRealStatus"),
            get_integer_status: sym!("fmi2GetIntegerStatus"),
            get_boolean_status: sym!("fmi2GetBooleanStatus"),
            get_string_status: sym!("fmi2GetStringStatus"),
            lib,
        }
    })
}

// ----- logging ----------------------------------------------------------

#[derive(Default)]
struct Log(Mutex<Vec<(i32, String, String, String)>>);

extern "C" fn log_callback(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let log = unsafe { &*(env as *const Log) };
    log.0
        .lock()
        .unwrap()
        .push((status, text(name), text(category), text(message)));
}

type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

fn callbacks(log: &Log) -> Fmi2CallbackFunctions {
    // A non-variadic function called through the variadic logger type with
    // the fixed arguments only (the FMU passes no variable arguments).
    let logger: Logger = unsafe {
        std::mem::transmute::<
            extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
            Logger,
        >(log_callback)
    };
    Fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}

// ----- resources --------------------------------------------------------

fn model_json() -> &'static str {
    static JSON: OnceLock<String> = OnceLock::new();
    JSON.get_or_init(|| hydrostat_fmu::model::tentacle::tentacle().to_json())
}

/// A resources folder in a temporary directory whose path has spaces.
struct Resources {
    root: PathBuf,
    dir: PathBuf,
    guid: String,
    def: FmuDefinition,
}

impl Resources {
    fn new(exciters: Exciters) -> Resources {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        let root =
            std::env::temp_dir().join(format!("hydrostat fmu test {} {n}", std::process::id()));
        let dir = root.join("my models").join("resources");
        std::fs::create_dir_all(&dir).unwrap();
        let name = match exciters {
            Exciters::File => "tentacle",
            Exciters::PerFibre => "tentacle_fibres",
        };
        let config = FmuConfig {
            name: name.into(),
            model: "model.json".into(),
            exciters,
            target_set: "tip".into(),
        };
        std::fs::write(dir.join("fmu.json"), config.to_json()).unwrap();
        std::fs::write(dir.join("model.json"), model_json()).unwrap();
        let def = FmuDefinition::from_json(config, model_json()).unwrap();
        Resources {
            root,
            dir,
            guid: def.guid.clone(),
            def,
        }
    }

    fn uri(&self) -> String {
        file_uri(&self.dir)
    }
}

impl Drop for Resources {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

fn file_uri(p: &std::path::Path) -> String {
    let mut s = String::from("file://");
    for b in p.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-_.~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

fn tentacle() -> &'static Resources {
    static R: OnceLock<Resources> = OnceLock::new();
    R.get_or_init(|| Resources::new(Exciters::File))
}

fn fibres() -> &'static Resources {
    static R: OnceLock<Resources> = OnceLock::new();
    R.get_or_init(|| Resources::new(Exciters::PerFibre))
}

// ----- an instance ------------------------------------------------------

struct Fmu {
    c: Comp,
    log: Box<Log>,
    n_points: usize,
    n_exciters: usize,
    rest: Vec<[f64; 3]>,
}

unsafe impl Send for Fmu {}

fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

impl Fmu {
    fn try_new(res: &Resources, guid: &str, uri: &str, logging_on: bool) -> (Comp, Box<Log>) {
        let log = Box::<Log>::default();
        let cb = callbacks(&log);
        let (name, guid, uri) = (cstr("inst"), cstr(guid), cstr(uri));
        let c = unsafe {
            (api().instantiate)(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                uri.as_ptr(),
                &cb,
                0,
                logging_on as c_int,
            )
        };
        let _ = res;
        (c, log)
    }

    fn new(res: &Resources) -> Fmu {
        Fmu::with_logging(res, false)
    }

    fn with_logging(res: &Resources, logging_on: bool) -> Fmu {
        let (c, log) = Fmu::try_new(res, &res.guid, &res.uri(), logging_on);
        assert!(
            !c.is_null(),
            "instantiate failed: {:?}",
            log.0.lock().unwrap()
        );
        let model = &res.def.model;
        let rest =
            hydrostat_fmu::inverse::Controller::points(model, res.def.target_set, &model.rest)
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect::<Vec<_>>();
        Fmu {
            c,
            log,
            n_points: rest.len(),
            n_exciters: model.n_exciters(),
            rest,
        }
    }

    /// Instantiated → stepComplete at t = 0.
    fn initialised(res: &Resources) -> Fmu {
        let f = Fmu::new(res);
        f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 0, 0.0) });
        f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
        f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
        f
    }

    fn messages(&self) -> Vec<(i32, String, String, String)> {
        self.log.0.lock().unwrap().clone()
    }

    fn last_message(&self) -> String {
        self.messages()
            .last()
            .map(|m| m.3.clone())
            .unwrap_or_default()
    }

    fn clear_log(&self) {
        self.log.0.lock().unwrap().clear();
    }

    fn ok(&self, status: c_int) {
        assert!(status == OK, "status {status}: {:?}", self.messages());
    }

    fn get_real(&self, vrs: &[Vr]) -> (i32, Vec<f64>) {
        let mut v = vec![0.0; vrs.len()];
        let s = unsafe { (api().get_real)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }

    fn reals(&self, vrs: &[Vr]) -> Vec<f64> {
        let (s, v) = self.get_real(vrs);
        self.ok(s);
        v
    }

    fn set_real(&self, vrs: &[Vr], values: &[f64]) -> i32 {
        unsafe { (api().set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn get_int(&self, vrs: &[Vr]) -> (i32, Vec<i32>) {
        let mut v = vec![0; vrs.len()];
        let s = unsafe { (api().get_integer)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }

    fn set_int(&self, vrs: &[Vr], values: &[i32]) -> i32 {
        unsafe { (api().set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn set_bool(&self, vrs: &[Vr], values: &[i32]) -> i32 {
        unsafe { (api().set_boolean)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    fn do_step(&self, t: f64, h: f64) -> i32 {
        unsafe { (api().do_step)(self.c, t, h, 1) }
    }

    fn target_vrs(&self) -> Vec<Vr> {
        (0..3 * self.n_points as u32)
            .map(|k| VR_TARGET_BASE + k)
            .collect()
    }

    fn output_vrs(&self) -> Vec<Vr> {
        let mut v: Vec<Vr> = (0..self.n_exciters as u32)
            .map(|j| VR_ACTIVATION_BASE + j)
            .collect();
        v.extend((0..3 * self.n_points as u32).map(|k| VR_MARKER_BASE + k));
        v.push(VR_TRACKING_ERROR);
        v
    }

    /// Sets the elongation targets for time t (and their velocities when
    /// `derivatives`).
    fn set_targets(&self, t: f64, derivatives: bool) {
        let (x, v) = targets(&self.rest, t);
        self.ok(self.set_real(&self.target_vrs(), &x));
        if derivatives {
            let vrs = self.target_vrs();
            let order = vec![1; vrs.len()];
            self.ok(unsafe {
                (api().set_real_input_derivatives)(
                    self.c,
                    vrs.as_ptr(),
                    vrs.len(),
                    order.as_ptr(),
                    v.as_ptr(),
                )
            });
        }
    }

    /// `n` steps of `h` from `t0` along the elongation; the outputs after
    /// each step as bits.
    fn run(&self, t0: f64, n: usize, h: f64, derivatives: bool) -> Vec<Vec<u64>> {
        let mut out = Vec::new();
        let outputs = self.output_vrs();
        for k in 0..n {
            let t = t0 + k as f64 * h;
            self.set_targets(t, derivatives);
            let s = self.do_step(t, h);
            assert!(
                s == OK || s == WARNING,
                "step at {t}: {s} {:?}",
                self.messages()
            );
            out.push(self.reals(&outputs).iter().map(|v| v.to_bits()).collect());
        }
        out
    }

    fn get_state(&self) -> State {
        let mut s: State = null_mut();
        self.ok(unsafe { (api().get_fmu_state)(self.c, &mut s) });
        assert!(!s.is_null());
        s
    }

    fn serialize(&self, s: State) -> Vec<u8> {
        let mut n = 0usize;
        self.ok(unsafe { (api().serialized_fmu_state_size)(self.c, s, &mut n) });
        let mut buf = vec![0u8; n];
        self.ok(unsafe {
            (api().serialize_fmu_state)(self.c, s, buf.as_mut_ptr() as *mut c_char, n)
        });
        buf
    }

    fn deserialize(&self, bytes: &[u8]) -> (i32, State) {
        let mut s: State = null_mut();
        let st = unsafe {
            (api().de_serialize_fmu_state)(
                self.c,
                bytes.as_ptr() as *const c_char,
                bytes.len(),
                &mut s,
            )
        };
        (st, s)
    }

    fn free_state(&self, mut s: State) {
        self.ok(unsafe { (api().free_fmu_state)(self.c, &mut s) });
        assert!(s.is_null());
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { (api().free_instance)(self.c) };
    }
}

/// Elongation: the tip points move −x by 20 mm with a smooth cubic over 1 s.
fn targets(rest: &[[f64; 3]], t: f64) -> (Vec<f64>, Vec<f64>) {
    let tau = t.clamp(0.0, 1.0);
    let s = 3.0 * tau * tau - 2.0 * tau * tau * tau;
    let ds = if (0.0..1.0).contains(&t) {
        6.0 * tau - 6.0 * tau * tau
    } else {
        0.0
    };
    let mut x = Vec::new();
    let mut v = Vec::new();
    for p in rest {
        x.extend([p[0] - 0.02 * s, p[1], p[2]]);
        v.extend([-0.02 * ds, 0.0, 0.0]);
    }
    (x, v)
}

// ----- tests --------------------------------------------------------------

#[test]
fn all_34_symbols_are_exported() {
    let api = api();
    for f in Function::ALL {
        let name = format!("{}\0", f.name());
        let sym: Result<libloading::Symbol<'_, *const c_void>, _> =
            unsafe { api.lib.get(name.as_bytes()) };
        assert!(sym.is_ok(), "{} is not exported", f.name());
    }
    assert_eq!(Function::ALL.len(), 34);
    let v = unsafe { CStr::from_ptr((api.get_version)()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
    let p = unsafe { CStr::from_ptr((api.get_types_platform)()) };
    assert_eq!(p.to_str().unwrap(), "default");
}

#[test]
fn full_life_cycle() {
    let res = tentacle();
    let f = Fmu::with_logging(res, true);
    assert!(
        f.messages()
            .iter()
            .any(|m| m.2 == "logEvents" && m.3.contains("instantiated")),
        "{:?}",
        f.messages()
    );
    f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 1, 1.0) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    // initial outputs: the rest state
    let markers0 = f.reals(
        &(0..3 * f.n_points as u32)
            .map(|k| VR_MARKER_BASE + k)
            .collect::<Vec<_>>(),
    );
    let rest: Vec<f64> = f.rest.iter().flatten().copied().collect();
    assert_eq!(markers0, rest);
    f.set_targets(0.0, false);
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    let n = 30;
    let out = f.run(0.0, n, 0.01, true);
    let last = f.reals(&f.output_vrs());
    assert_eq!(
        out.last().unwrap(),
        &last.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let acts = &last[..f.n_exciters];
    assert!(acts.iter().all(|a| (0.0..=1.0).contains(a)), "{acts:?}");
    assert!(
        acts.iter().any(|&a| a > 0.0),
        "no muscle activated: {acts:?}"
    );
    // the tip moved in −x
    let tip_x = last[f.n_exciters];
    assert!(
        tip_x < f.rest[0][0],
        "tip x {tip_x} did not move below {}",
        f.rest[0][0]
    );
    let (s, qp) = f.get_int(&[VR_QP_STATUS]);
    f.ok(s);
    assert_eq!(qp[0], 0, "the last step's QP is not optimal");
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.3).abs() < 1e-12, "{t}");
    let mut term = 1;
    f.ok(unsafe { (api().get_boolean_status)(f.c, 3, &mut term) });
    assert_eq!(term, 0);
    let msgs = f.messages();
    assert!(msgs.iter().any(|m| m.2 == "logStep"), "no logStep messages");
    f.ok(unsafe { (api().terminate)(f.c) });
    // outputs are still readable
    f.reals(&[VR_TRACKING_ERROR]);
    // reset: back to the start values
    f.ok(unsafe { (api().reset)(f.c) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    assert_eq!(
        f.reals(&[VR_MARKER_BASE, VR_TARGET_BASE]),
        vec![f.rest[0][0], f.rest[0][0]]
    );
}

#[test]
fn variable_communication_steps() {
    let f = Fmu::initialised(tentacle());
    // steps as differences of times, as masters pass them
    let times = [0.0, 0.01, 0.035, 0.04, 0.0725, 0.1, 0.13];
    for w in times.windows(2) {
        f.set_targets(w[0], false);
        let s = f.do_step(w[0], w[1] - w[0]);
        assert!(s == OK || s == WARNING, "{s}: {:?}", f.messages());
    }
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.13).abs() < 1e-12);
    // a communication point off by more than the tolerance is refused, within it accepted
    assert_eq!(f.do_step(0.2, 0.01), ERROR);
    assert!(
        f.last_message().contains("is not the FMU's time"),
        "{}",
        f.last_message()
    );
    let s = f.do_step(0.13 + 1e-13, 0.01);
    assert!(s == OK || s == WARNING);
    assert_eq!(f.do_step(0.14, 0.0), ERROR);
    assert_eq!(f.do_step(0.14, -0.01), ERROR);
    assert_eq!(f.do_step(0.14, f64::NAN), ERROR);
}

#[test]
fn stop_time_is_enforced() {
    let f = Fmu::new(tentacle());
    f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 1, 0.02) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.02) <= WARNING);
    assert_eq!(f.do_step(0.02, 0.01), ERROR);
    assert!(f.last_message().contains("stopTime"));
}

/// Calls `func` with harmless valid arguments; returns its status (None for
/// the functions without an instance).
fn call(f: &Fmu, func: Function) -> Option<i32> {
    let a = api();
    let c = f.c;
    let vr = [VR_TRACKING_ERROR];
    let ivr = [VR_QP_STATUS];
    let mut r = [0.0];
    let mut i = [0];
    let mut st: State = null_mut();
    let target = [VR_TARGET_BASE];
    let x = [f.rest[0][0]];
    let order = [1];
    unsafe {
        Some(match func {
            Function::GetTypesPlatform
            | Function::GetVersion
            | Function::Instantiate
            | Function::FreeInstance => return None,
            Function::SetDebugLogging => (a.set_debug_logging)(c, 0, 0, null()),
            Function::SetupExperiment => (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            Function::EnterInitializationMode => (a.enter_initialization_mode)(c),
            Function::ExitInitializationMode => (a.exit_initialization_mode)(c),
            Function::Terminate => (a.terminate)(c),
            Function::Reset => (a.reset)(c),
            Function::GetReal => (a.get_real)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
            Function::GetInteger => (a.get_integer)(c, ivr.as_ptr(), 1, i.as_mut_ptr()),
            Function::GetBoolean => (a.get_boolean)(c, null(), 0, null_mut()),
            Function::GetString => (a.get_string)(c, null(), 0, null_mut()),
            Function::SetReal => (a.set_real)(c, target.as_ptr(), 1, x.as_ptr()),
            Function::SetInteger => (a.set_integer)(c, null(), 0, null()),
            Function::SetBoolean => (a.set_boolean)(c, null(), 0, null()),
            Function::SetString => (a.set_string)(c, null(), 0, null()),
            Function::GetFmuState => {
                let s = (a.get_fmu_state)(c, &mut st);
                if !st.is_null() {
                    (a.free_fmu_state)(c, &mut st);
                }
                s
            }
            Function::SetFmuState => (a.set_fmu_state)(c, null_mut()),
            Function::FreeFmuState => (a.free_fmu_state)(c, &mut st),
            Function::SerializedFmuStateSize => {
                (a.serialized_fmu_state_size)(c, null_mut(), null_mut())
            }
            Function::SerializeFmuState => (a.serialize_fmu_state)(c, null_mut(), null_mut(), 0),
            Function::DeSerializeFmuState => (a.de_serialize_fmu_state)(c, null(), 0, &mut st),
            Function::GetDirectionalDerivative => {
                (a.get_directional_derivative)(c, null(), 0, null(), 0, null(), null_mut())
            }
            Function::SetRealInputDerivatives => {
                (a.set_real_input_derivatives)(c, target.as_ptr(), 1, order.as_ptr(), r.as_ptr())
            }
            Function::GetRealOutputDerivatives => {
                (a.get_real_output_derivatives)(c, null(), 0, null(), null_mut())
            }
            Function::DoStep => (a.do_step)(c, 0.0, 0.01, 1),
            Function::CancelStep => (a.cancel_step)(c),
            Function::GetStatus => (a.get_status)(c, 0, i.as_mut_ptr()),
            Function::GetRealStatus => (a.get_real_status)(c, 2, r.as_mut_ptr()),
            Function::GetIntegerStatus => (a.get_integer_status)(c, 0, i.as_mut_ptr()),
            Function::GetBooleanStatus => (a.get_boolean_status)(c, 3, i.as_mut_ptr()),
            Function::GetStringStatus => {
                let mut p: *const c_char = null();
                (a.get_string_status)(c, 1, &mut p)
            }
        })
    }
}

/// An instance in each reachable state.
fn in_state(s: MachineState) -> Fmu {
    let res = tentacle();
    match s {
        MachineState::Instantiated => Fmu::new(res),
        MachineState::InitializationMode => {
            let f = Fmu::new(res);
            f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
            f
        }
        MachineState::StepComplete => Fmu::initialised(res),
        MachineState::StepFailed => {
            let f = Fmu::initialised(res);
            assert_eq!(f.do_step(0.0, 1e300), DISCARD, "{:?}", f.messages());
            f
        }
        MachineState::Terminated => {
            let f = Fmu::initialised(res);
            f.ok(unsafe { (api().terminate)(f.c) });
            f
        }
        other => panic!("state {other:?} is not reachable from outside"),
    }
}

#[test]
fn every_wrong_state_call_is_refused_and_changes_nothing() {
    let states = [
        MachineState::Instantiated,
        MachineState::InitializationMode,
        MachineState::StepComplete,
        MachineState::StepFailed,
        MachineState::Terminated,
    ];
    let mut refused = 0;
    for s in states {
        let f = in_state(s);
        for func in Function::ALL {
            if func.allowed().contains(s) {
                continue;
            }
            f.clear_log();
            let Some(status) = call(&f, func) else {
                continue;
            };
            assert_eq!(
                status,
                ERROR,
                "{} in {} returned {status}",
                func.name(),
                s.name()
            );
            let m = f.last_message();
            assert!(
                m.contains(func.name())
                    && m.contains(&format!("not allowed in state {}", s.name())),
                "{} in {}: message {m:?}",
                func.name(),
                s.name()
            );
            refused += 1;
        }
        // still in state s: every function allowed there and harmless is accepted
        for func in [
            Function::GetReal,
            Function::SetReal,
            Function::DoStep,
            Function::EnterInitializationMode,
        ] {
            if func.allowed().contains(s) {
                let st = call(&f, func).unwrap();
                assert!(
                    st == OK || st == WARNING,
                    "{} in {} after refused calls: {st} {:?}",
                    func.name(),
                    s.name(),
                    f.messages()
                );
                break;
            }
        }
    }
    let expected: usize = states
        .iter()
        .map(|&s| {
            Function::ALL
                .iter()
                .filter(|f| {
                    !f.allowed().contains(s)
                        && !matches!(
                            f,
                            Function::GetTypesPlatform
                                | Function::GetVersion
                                | Function::Instantiate
                                | Function::FreeInstance
                        )
                })
                .count()
        })
        .sum();
    assert_eq!(refused, expected);
}

#[test]
fn unknown_and_mistyped_value_references() {
    let f = Fmu::initialised(tentacle());
    let (s, _) = f.get_real(&[999_999]);
    assert_eq!(s, ERROR);
    assert!(
        f.last_message().contains("unknown value reference 999999"),
        "{}",
        f.last_message()
    );
    let (s, _) = f.get_real(&[VR_TRACKING_ERROR, VR_TARGET_BASE + 3 * 16]);
    assert_eq!(s, ERROR);
    let (s, _) = f.get_int(&[VR_TRACKING_ERROR]);
    assert_eq!(s, ERROR);
    assert!(
        f.last_message().contains("tracking_error") && f.last_message().contains("not a Integer"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.set_real(&[VR_ACTIVATION_BASE], &[0.5]), ERROR);
    assert!(
        f.last_message().contains("is an output"),
        "{}",
        f.last_message()
    );
    assert_eq!(f.set_real(&[VR_EXCITATION_BASE + 16], &[0.5]), ERROR);
    // a fixed parameter after initialisation
    assert_eq!(f.set_bool(&[9], &[1]), ERROR);
    assert!(
        f.last_message().contains("fixed parameter"),
        "{}",
        f.last_message()
    );
    // a bad parameter value
    assert_eq!(f.set_int(&[1], &[7]), ERROR);
    assert!(
        f.last_message().contains("mode = 7"),
        "{}",
        f.last_message()
    );
    // strings: none
    let vr = [1u32];
    let mut p: *const c_char = null();
    assert_eq!(
        unsafe { (api().get_string)(f.c, vr.as_ptr(), 1, &mut p) },
        ERROR
    );
    // a tunable parameter mid-run is fine, and read back
    f.ok(f.set_real(&[4], &[0.02]));
    assert_eq!(f.reals(&[4]), vec![0.02]);
    // a refused call changed nothing: the instance steps on
    assert!(f.do_step(0.0, 0.01) <= WARNING);
}

#[test]
fn nan_and_inf_inputs_are_refused_and_the_instance_stays_usable() {
    let f = Fmu::initialised(tentacle());
    let x0 = f.reals(&[VR_TARGET_BASE])[0];
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(
            f.set_real(&[VR_TARGET_BASE + 1, VR_TARGET_BASE], &[0.0, bad]),
            ERROR
        );
        assert!(
            f.last_message().contains("target[1].x") && f.last_message().contains("not finite"),
            "{}",
            f.last_message()
        );
        // nothing was set, not even the valid first value
        assert_eq!(
            f.reals(&[VR_TARGET_BASE, VR_TARGET_BASE + 1]),
            vec![x0, f.rest[0][1]]
        );
        assert_eq!(f.set_real(&[2], &[bad]), ERROR); // h
        assert_eq!(f.set_real(&[VR_EXCITATION_BASE], &[bad]), ERROR);
        let vr = [VR_TARGET_BASE];
        let order = [1];
        let v = [bad];
        assert_eq!(
            unsafe {
                (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 1, order.as_ptr(), v.as_ptr())
            },
            ERROR
        );
    }
    // a derivative that makes the extrapolated target overflow is refused at the step
    let vr = [VR_TARGET_BASE];
    let v = [1.7e308];
    let order = [1];
    f.ok(unsafe {
        (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 1, order.as_ptr(), v.as_ptr())
    });
    assert_eq!(f.do_step(0.0, 10.0), ERROR);
    assert!(
        f.last_message().contains("not finite"),
        "{}",
        f.last_message()
    );
    // a valid new input: usable again
    f.set_targets(0.0, true);
    assert!(f.do_step(0.0, 0.01) <= WARNING, "{:?}", f.messages());
    // and after a reset
    f.ok(unsafe { (api().reset)(f.c) });
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.01) <= WARNING);
}

#[test]
fn null_pointers_are_refused() {
    let a = api();
    let f = Fmu::initialised(tentacle());
    let c = f.c;
    let vr = [VR_TRACKING_ERROR];
    let mut r = [0.0];
    unsafe {
        assert_eq!((a.get_real)(c, null(), 1, r.as_mut_ptr()), ERROR);
        assert!(
            f.last_message().contains("vr[] is NULL"),
            "{}",
            f.last_message()
        );
        assert_eq!((a.get_real)(c, vr.as_ptr(), 1, null_mut()), ERROR);
        assert!(f.last_message().contains("value[] is NULL"));
        assert_eq!((a.get_real)(c, null(), 0, null_mut()), OK);
        assert_eq!((a.set_real)(c, vr.as_ptr(), 1, null()), ERROR);
        assert_eq!((a.get_integer)(c, null(), 1, null_mut()), ERROR);
        assert_eq!((a.get_boolean)(c, null(), 1, null_mut()), ERROR);
        assert_eq!((a.set_integer)(c, null(), 1, null()), ERROR);
        assert_eq!((a.set_boolean)(c, null(), 1, null()), ERROR);
        assert_eq!((a.set_string)(c, null(), 1, null()), ERROR);
        assert_eq!((a.get_string)(c, null(), 1, null_mut()), ERROR);
        assert_eq!(
            (a.set_real_input_derivatives)(c, vr.as_ptr(), 1, null(), r.as_ptr()),
            ERROR
        );
        assert_eq!((a.set_debug_logging)(c, 1, 1, null()), ERROR);
        let cats = [null::<c_char>()];
        assert_eq!((a.set_debug_logging)(c, 1, 1, cats.as_ptr()), ERROR);
        assert_eq!((a.get_fmu_state)(c, null_mut()), ERROR);
        assert_eq!((a.set_fmu_state)(c, null_mut()), ERROR);
        assert_eq!((a.free_fmu_state)(c, null_mut()), ERROR);
        let mut st: State = null_mut();
        assert_eq!((a.free_fmu_state)(c, &mut st), OK); // freeing NULL is a no-op
        assert_eq!(
            (a.serialized_fmu_state_size)(c, null_mut(), null_mut()),
            ERROR
        );
        let s = f.get_state();
        assert_eq!((a.serialized_fmu_state_size)(c, s, null_mut()), ERROR);
        assert_eq!((a.serialize_fmu_state)(c, s, null_mut(), 100_000), ERROR);
        assert_eq!((a.de_serialize_fmu_state)(c, null(), 10, &mut st), ERROR);
        assert_eq!(
            (a.de_serialize_fmu_state)(c, [0u8; 4].as_ptr() as *const c_char, 4, null_mut()),
            ERROR
        );
        // a pointer that is not an FMU state of this library
        let mut fake = [0u64; 16];
        assert_eq!((a.set_fmu_state)(c, fake.as_mut_ptr() as State), ERROR);
        assert!(
            f.last_message().contains("not an FMU state"),
            "{}",
            f.last_message()
        );
        f.free_state(s);
        assert_eq!((a.get_real_status)(c, 2, null_mut()), ERROR);
        assert_eq!((a.get_boolean_status)(c, 3, null_mut()), ERROR);
        assert_eq!((a.get_status)(c, 0, null_mut()), ERROR);
        assert_eq!((a.get_real_status)(c, 17, r.as_mut_ptr()), ERROR);
        // every function with a NULL component: fmi2Error, no crash
        let n = null_mut();
        assert_eq!((a.set_debug_logging)(n, 0, 0, null()), ERROR);
        assert_eq!((a.setup_experiment)(n, 0, 0.0, 0.0, 0, 0.0), ERROR);
        for g in [
            a.enter_initialization_mode,
            a.exit_initialization_mode,
            a.terminate,
            a.reset,
            a.cancel_step,
        ] {
            assert_eq!(g(n), ERROR);
        }
        assert_eq!((a.get_real)(n, vr.as_ptr(), 1, r.as_mut_ptr()), ERROR);
        assert_eq!((a.do_step)(n, 0.0, 0.01, 1), ERROR);
        assert_eq!((a.get_fmu_state)(n, &mut st), ERROR);
        assert_eq!((a.get_real_status)(n, 2, r.as_mut_ptr()), ERROR);
        (a.free_instance)(n);
        // the instance is still fine
        assert!(f.do_step(0.0, 0.01) <= WARNING);
    }
}

#[test]
fn instantiate_refuses_bad_arguments_with_a_message() {
    let a = api();
    let res = tentacle();
    let log = Log::default();
    let cb = callbacks(&log);
    let (name, guid, uri) = (cstr("x"), cstr(&res.guid), cstr(&res.uri()));
    let last = || {
        log.0
            .lock()
            .unwrap()
            .last()
            .map(|m| m.3.clone())
            .unwrap_or_default()
    };
    unsafe {
        assert!(
            (a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), uri.as_ptr(), null(), 0, 0).is_null()
        );
        assert!((a.instantiate)(null(), 1, guid.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null());
        assert!(last().contains("instanceName is NULL"));
        assert!(
            (a.instantiate)(name.as_ptr(), 0, guid.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null()
        );
        assert!(last().contains("co-simulation only"), "{}", last());
        assert!((a.instantiate)(name.as_ptr(), 1, null(), uri.as_ptr(), &cb, 0, 0).is_null());
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), null(), &cb, 0, 0).is_null());
        assert!(last().contains("fmuResourceLocation is NULL"));
        let wrong = cstr("{00000000-0000-0000-0000-000000000000}");
        assert!(
            (a.instantiate)(name.as_ptr(), 1, wrong.as_ptr(), uri.as_ptr(), &cb, 0, 0).is_null()
        );
        assert!(last().contains("GUID"), "{}", last());
        // a missing folder, named with % and # (escaped in the message)
        let missing = std::env::temp_dir().join("no such 100% #1 folder");
        let u = cstr(&file_uri(&missing));
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        let m = last();
        assert!(
            m.contains("no such 100%% ##1 folder/fmu.json") && m.contains("No such file"),
            "{m}"
        );
        // a corrupt model file
        let broken = Resources::new(Exciters::File);
        std::fs::write(
            broken.dir.join("model.json"),
            "{\"format\": \"hydrostat-model\", ",
        )
        .unwrap();
        let u = cstr(&broken.uri());
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        let m = last();
        assert!(m.contains("model.json") && m.contains("not valid"), "{m}");
        // an invalid model (an element with an out-of-range node)
        let mut file = hydrostat_fmu::model::tentacle::tentacle();
        file.elements[3].nodes[0] = 100_000;
        std::fs::write(broken.dir.join("model.json"), file.to_json()).unwrap();
        assert!((a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0).is_null());
        assert!(last().contains("element 3"), "{}", last());
        // plain file:/ and file://localhost/ forms work
        for form in [
            res.uri().replacen("file://", "file:", 1),
            res.uri().replacen("file://", "file://localhost", 1),
        ] {
            let u = cstr(&form);
            let c = (a.instantiate)(name.as_ptr(), 1, guid.as_ptr(), u.as_ptr(), &cb, 0, 0);
            assert!(!c.is_null(), "{form}: {}", last());
            (a.free_instance)(c);
        }
    }
}

#[test]
fn debug_logging_categories_are_honoured() {
    let f = Fmu::initialised(tentacle());
    // loggingOn = false: errors only
    f.clear_log();
    f.ok(unsafe { (api().reset)(f.c) });
    assert!(f.do_step(0.0, 0.01) == ERROR);
    let m = f.messages();
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(
        (m[0].0, m[0].2.as_str(), m[0].1.as_str()),
        (ERROR, "logStatusError", "inst")
    );
    // switch on logEvents only
    let cats = [cstr("logEvents")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    f.ok(unsafe { (api().set_debug_logging)(f.c, 1, 1, ptrs.as_ptr()) });
    f.clear_log();
    f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
    f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
    assert!(f.do_step(0.0, 0.01) <= WARNING);
    let m = f.messages();
    assert!(
        m.iter().all(|x| x.2 == "logEvents") && m.len() == 2,
        "{m:?}"
    );
    // errors off too
    let cats = [cstr("logStatusError")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    f.ok(unsafe { (api().set_debug_logging)(f.c, 0, 1, ptrs.as_ptr()) });
    f.clear_log();
    assert_eq!(f.do_step(5.0, 0.01), ERROR);
    assert!(f.messages().is_empty());
    // unknown categories: a warning
    let cats = [cstr("logNonsense")];
    let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    assert_eq!(
        unsafe { (api().set_debug_logging)(f.c, 1, 1, ptrs.as_ptr()) },
        WARNING
    );
    // all on
    f.ok(unsafe { (api().set_debug_logging)(f.c, 1, 0, null()) });
    f.clear_log();
    assert!(f.do_step(0.01, 0.01) <= WARNING);
    assert!(f.messages().iter().any(|m| m.2 == "logStep"));
}

#[test]
fn unsupported_functions_say_so() {
    let f = Fmu::initialised(tentacle());
    assert_eq!(call(&f, Function::GetDirectionalDerivative), Some(ERROR));
    assert!(f.last_message().contains("providesDirectionalDerivative"));
    assert_eq!(call(&f, Function::GetRealOutputDerivatives), Some(ERROR));
    assert!(f.last_message().contains("maxOutputDerivativeOrder"));
    assert_eq!(call(&f, Function::CancelStep), Some(ERROR));
    assert_eq!(call(&f, Function::GetStatus), Some(DISCARD));
    assert_eq!(call(&f, Function::GetIntegerStatus), Some(DISCARD));
    assert_eq!(call(&f, Function::GetStringStatus), Some(DISCARD));
    // input derivatives of order 2 and of excitations are ignored with a warning
    let vr = [VR_TARGET_BASE, VR_EXCITATION_BASE];
    let order = [2, 1];
    let v = [1.0, 1.0];
    assert_eq!(
        unsafe {
            (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 2, order.as_ptr(), v.as_ptr())
        },
        WARNING
    );
    // of an output: refused
    let vr = [VR_TRACKING_ERROR];
    assert_eq!(
        unsafe {
            (api().set_real_input_derivatives)(f.c, vr.as_ptr(), 1, order.as_ptr(), v.as_ptr())
        },
        ERROR
    );
}

#[test]
fn discarded_step_keeps_the_last_good_state_and_a_saved_state_recovers() {
    let f = Fmu::initialised(tentacle());
    f.run(0.0, 5, 0.01, false);
    let good = f.reals(&f.output_vrs());
    let saved = f.get_state();
    assert_eq!(f.do_step(0.05, 1e300), DISCARD, "{:?}", f.messages());
    assert!(
        f.last_message().contains("fmi2LastSuccessfulTime"),
        "{}",
        f.last_message()
    );
    let mut t = 0.0;
    f.ok(unsafe { (api().get_real_status)(f.c, 2, &mut t) });
    assert!((t - 0.05).abs() < 1e-12, "{t}");
    assert_eq!(
        f.reals(&f.output_vrs()),
        good,
        "outputs changed by the discarded step"
    );
    assert_eq!(f.do_step(0.05, 0.01), ERROR); // stepFailed
    f.ok(unsafe { (api().set_fmu_state)(f.c, saved) });
    assert!(f.do_step(0.05, 0.01) <= WARNING, "{:?}", f.messages());
    f.free_state(saved);
}

/// `matrix_reuse` (value reference 15): with N > 1 the saved state holds
/// the reused matrix's linearisation, which a restored instance (this one,
/// after running on, or a new one) reassembles.
fn replay_is_bit_identical(res: &Resources, matrix_reuse: i32) {
    let f = Fmu::initialised(res);
    f.ok(f.set_int(&[15], &[matrix_reuse]));
    f.run(0.0, 10, 0.01, true);
    let s = f.get_state();
    let bytes = f.serialize(s);
    let a = f.run(0.1, 10, 0.01, true);
    // restore the state object
    f.ok(unsafe { (api().set_fmu_state)(f.c, s) });
    let b = f.run(0.1, 10, 0.01, true);
    assert_eq!(a, b, "replay from fmi2SetFMUstate differs");
    // from the serialised bytes, in this instance and in a fresh one
    let (st, s2) = f.deserialize(&bytes);
    f.ok(st);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s2) });
    let c = f.run(0.1, 10, 0.01, true);
    assert_eq!(a, c, "replay from deserialised bytes differs");
    let g = Fmu::new(res);
    let (st, s3) = g.deserialize(&bytes);
    g.ok(st);
    g.ok(unsafe { (api().set_fmu_state)(g.c, s3) });
    // serialising the restored state gives the same bytes
    let s4 = g.get_state();
    assert!(g.serialize(s4) == bytes, "re-serialised bytes differ");
    let d = g.run(0.1, 10, 0.01, true);
    assert_eq!(a, d, "replay in a new instance differs");
    f.free_state(s);
    f.free_state(s2);
    g.free_state(s3);
    g.free_state(s4);
    // GetFMUstate into an existing state overwrites it in place: the same
    // handle, now holding the later state (t = 0.22 s, not 0.2 s: a replay
    // from 0.22 s is refused by an instance at 0.2 s)
    let mut s5 = f.get_state();
    let p = s5;
    f.run(0.2, 2, 0.01, true);
    f.ok(unsafe { (api().get_fmu_state)(f.c, &mut s5) });
    assert_eq!(p, s5);
    let after = f.run(0.22, 3, 0.01, true);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s5) });
    assert_eq!(
        f.run(0.22, 3, 0.01, true),
        after,
        "replay from the overwritten state"
    );
    // and fmi2DeSerializeFMUstate into an existing state, likewise: s5
    // becomes the state at 0.1 s
    let st = unsafe {
        (api().de_serialize_fmu_state)(f.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s5)
    };
    f.ok(st);
    assert_eq!(p, s5);
    f.ok(unsafe { (api().set_fmu_state)(f.c, s5) });
    assert_eq!(
        f.run(0.1, 10, 0.01, true),
        a,
        "replay from the state deserialised in place"
    );
    f.free_state(s5);
}

#[test]
fn serialisation_round_trip_replays_bit_identically() {
    replay_is_bit_identical(tentacle(), 1);
}

#[test]
fn serialisation_round_trip_replays_bit_identically_per_fibre() {
    replay_is_bit_identical(fibres(), 1);
}

/// Saved with the matrix one step old (steps 1, 4, 7, 10 assemble one);
/// the parameter takes effect (the lagged matrix changes the run's
/// outputs), so this is not the fresh-matrix case again.
#[test]
fn serialisation_round_trip_replays_bit_identically_with_a_reused_matrix() {
    for res in [tentacle(), fibres()] {
        replay_is_bit_identical(res, 3);
        let run = |matrix_reuse: i32| {
            let f = Fmu::initialised(res);
            f.ok(f.set_int(&[15], &[matrix_reuse]));
            f.run(0.0, 10, 0.01, true)
        };
        assert_ne!(run(1), run(3), "matrix_reuse = 3 ran as 1");
    }
}

#[test]
fn corrupted_and_foreign_state_bytes_are_refused() {
    let f = Fmu::initialised(tentacle());
    f.run(0.0, 3, 0.01, false);
    let s = f.get_state();
    let bytes = f.serialize(s);
    f.free_state(s);
    let refused = |b: &[u8], why: &str| {
        let (st, p) = f.deserialize(b);
        assert_eq!(st, ERROR, "{why}: accepted");
        assert!(p.is_null());
        assert!(
            f.last_message().contains(why),
            "{why}: {}",
            f.last_message()
        );
    };
    let mut b = bytes.clone();
    b[bytes.len() / 2] ^= 0x10;
    refused(&b, "checksum");
    refused(&bytes[..bytes.len() - 8], "truncated");
    refused(&bytes[..20], "too short");
    let mut b = bytes.clone();
    b[0] = b'X';
    refused(&b, "wrong magic");
    let mut b = bytes.clone();
    b[8] = 99;
    refused(&b, "format version 99");
    // another model's state
    let g = Fmu::initialised(fibres());
    let gs = g.get_state();
    let other = g.serialize(gs);
    g.free_state(gs);
    refused(&other, "another model");
    // the good bytes still work
    let (st, p) = f.deserialize(&bytes);
    f.ok(st);
    f.free_state(p);
}

#[test]
fn two_instances_in_two_threads_equal_serial_runs() {
    let res = tentacle();
    let serial_a = Fmu::initialised(res).run(0.0, 40, 0.01, true);
    let serial_b = Fmu::initialised(res).run(0.0, 40, 0.02, false);
    let fa = Fmu::initialised(res);
    let fb = Fmu::initialised(res);
    let ta = std::thread::spawn(move || fa.run(0.0, 40, 0.01, true));
    let tb = std::thread::spawn(move || fb.run(0.0, 40, 0.02, false));
    assert_eq!(ta.join().unwrap(), serial_a);
    assert_eq!(tb.join().unwrap(), serial_b);
}

#[test]
fn input_derivatives_are_used_as_target_velocity() {
    let res = tentacle();
    let rms = |derivatives: bool| {
        let f = Fmu::initialised(res);
        let n = 100;
        let mut sum = 0.0;
        for k in 0..n {
            let t = k as f64 * 0.01;
            f.set_targets(t, derivatives);
            assert!(f.do_step(t, 0.01) <= WARNING);
            let m = f.reals(
                &(0..3 * f.n_points as u32)
                    .map(|k| VR_MARKER_BASE + k)
                    .collect::<Vec<_>>(),
            );
            let (x, _) = targets(&f.rest, t + 0.01);
            sum += m.iter().zip(&x).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / f.n_points as f64;
        }
        (sum / n as f64).sqrt()
    };
    let with = rms(true);
    let without = rms(false);
    println!("tip RMS against the true trajectory: {with:.3e} m with input derivatives, {without:.3e} m without");
    assert!(
        with < without,
        "with derivatives {with} m, without {without} m"
    );
    // forward mode drives the excitations
    let f = Fmu::initialised(res);
    f.ok(f.set_int(&[1], &[1]));
    f.ok(f.set_real(&[VR_EXCITATION_BASE + 3], &[2.0]));
    assert!(f.do_step(0.0, 0.01) <= WARNING);
    let a = f.reals(
        &(0..f.n_exciters as u32)
            .map(|j| VR_ACTIVATION_BASE + j)
            .collect::<Vec<_>>(),
    );
    assert_eq!(a[3], 1.0, "excitation clamped to 1: {a:?}");
    assert!(a.iter().enumerate().all(|(j, &x)| j == 3 || x == 0.0));
    assert_eq!(f.get_int(&[VR_QP_STATUS]).1[0], -1);
}
