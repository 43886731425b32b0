//! The master's side of the tests: the FMU library loaded once with
//! libloading (its 34 functions as typed pointers), a logger callback that
//! records every message, the tentacle's resources in a temporary folder
//! whose path has spaces, and an instance with the calls the tests make.

use hydrostat_fmu::fmi::types::Fmi2CallbackFunctions;
use hydrostat_fmu::fmi::variables::{
    VR_ACTIVATION_BASE, VR_MARKER_BASE, VR_TARGET_BASE, VR_TRACKING_ERROR,
};
use hydrostat_fmu::fmi::{Exciters, FmuConfig, FmuDefinition};
use libloading::Library;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::PathBuf;
use std::ptr::null_mut;
use std::sync::{Mutex, OnceLock};

pub const OK: i32 = 0;
pub const WARNING: i32 = 1;
pub const DISCARD: i32 = 2;
pub const ERROR: i32 = 3;

pub type Comp = *mut c_void;
pub type State = *mut c_void;
pub type Vr = u32;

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
pub struct Api {
    pub lib: Library,
    pub get_types_platform: unsafe extern "C" fn() -> *const c_char,
    pub get_version: unsafe extern "C" fn() -> *const c_char,
    pub set_debug_logging: unsafe extern "C" fn(Comp, c_int, usize, *const *const c_char) -> c_int,
    pub instantiate: FInstantiate,
    pub free_instance: unsafe extern "C" fn(Comp),
    pub setup_experiment: unsafe extern "C" fn(Comp, c_int, f64, f64, c_int, f64) -> c_int,
    pub enter_initialization_mode: FComp,
    pub exit_initialization_mode: FComp,
    pub terminate: FComp,
    pub reset: FComp,
    pub get_real: FGetReal,
    pub get_integer: FGetInt,
    pub get_boolean: FGetInt,
    pub get_string: FGetStr,
    pub set_real: FSetReal,
    pub set_integer: FSetInt,
    pub set_boolean: FSetInt,
    pub set_string: FSetStr,
    pub get_fmu_state: unsafe extern "C" fn(Comp, *mut State) -> c_int,
    pub set_fmu_state: unsafe extern "C" fn(Comp, State) -> c_int,
    pub free_fmu_state: unsafe extern "C" fn(Comp, *mut State) -> c_int,
    pub serialized_fmu_state_size: unsafe extern "C" fn(Comp, State, *mut usize) -> c_int,
    pub serialize_fmu_state: unsafe extern "C" fn(Comp, State, *mut c_char, usize) -> c_int,
    pub de_serialize_fmu_state:
        unsafe extern "C" fn(Comp, *const c_char, usize, *mut State) -> c_int,
    pub get_directional_derivative: unsafe extern "C" fn(
        Comp,
        *const Vr,
        usize,
        *const Vr,
        usize,
        *const f64,
        *mut f64,
    ) -> c_int,
    pub set_real_input_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *const f64) -> c_int,
    pub get_real_output_derivatives:
        unsafe extern "C" fn(Comp, *const Vr, usize, *const c_int, *mut f64) -> c_int,
    pub do_step: unsafe extern "C" fn(Comp, f64, f64, c_int) -> c_int,
    pub cancel_step: FComp,
    pub get_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_real_status: unsafe extern "C" fn(Comp, c_int, *mut f64) -> c_int,
    pub get_integer_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_boolean_status: unsafe extern "C" fn(Comp, c_int, *mut c_int) -> c_int,
    pub get_string_status: unsafe extern "C" fn(Comp, c_int, *mut *const c_char) -> c_int,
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

pub fn api() -> &'static Api {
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
pub struct Log(pub Mutex<Vec<(i32, String, String, String)>>);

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

pub fn callbacks(log: &Log) -> Fmi2CallbackFunctions {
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
pub struct Resources {
    pub root: PathBuf,
    pub dir: PathBuf,
    pub guid: String,
    pub def: FmuDefinition,
}

impl Resources {
    pub fn new(exciters: Exciters) -> Resources {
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

    pub fn uri(&self) -> String {
        file_uri(&self.dir)
    }
}

impl Drop for Resources {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

pub fn file_uri(p: &std::path::Path) -> String {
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

/// The tentacle's resources, a folder of the test's own (removed when it
/// is dropped: a shared static one was never dropped, and every run left
/// its folders in the temporary directory).
pub fn tentacle() -> Resources {
    Resources::new(Exciters::File)
}

/// The per-fibre tentacle's resources, as [`tentacle`].
pub fn fibres() -> Resources {
    Resources::new(Exciters::PerFibre)
}

// ----- an instance ------------------------------------------------------

pub struct Fmu {
    pub c: Comp,
    pub log: Box<Log>,
    pub n_points: usize,
    pub n_exciters: usize,
    pub rest: Vec<[f64; 3]>,
}

unsafe impl Send for Fmu {}

pub fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}

impl Fmu {
    pub fn try_new(res: &Resources, guid: &str, uri: &str, logging_on: bool) -> (Comp, Box<Log>) {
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

    pub fn new(res: &Resources) -> Fmu {
        Fmu::with_logging(res, false)
    }

    pub fn with_logging(res: &Resources, logging_on: bool) -> Fmu {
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
    pub fn initialised(res: &Resources) -> Fmu {
        let f = Fmu::new(res);
        f.ok(unsafe { (api().setup_experiment)(f.c, 0, 0.0, 0.0, 0, 0.0) });
        f.ok(unsafe { (api().enter_initialization_mode)(f.c) });
        f.ok(unsafe { (api().exit_initialization_mode)(f.c) });
        f
    }

    pub fn messages(&self) -> Vec<(i32, String, String, String)> {
        self.log.0.lock().unwrap().clone()
    }

    pub fn last_message(&self) -> String {
        self.messages()
            .last()
            .map(|m| m.3.clone())
            .unwrap_or_default()
    }

    pub fn clear_log(&self) {
        self.log.0.lock().unwrap().clear();
    }

    pub fn ok(&self, status: c_int) {
        assert!(status == OK, "status {status}: {:?}", self.messages());
    }

    pub fn get_real(&self, vrs: &[Vr]) -> (i32, Vec<f64>) {
        let mut v = vec![0.0; vrs.len()];
        let s = unsafe { (api().get_real)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }

    pub fn reals(&self, vrs: &[Vr]) -> Vec<f64> {
        let (s, v) = self.get_real(vrs);
        self.ok(s);
        v
    }

    pub fn set_real(&self, vrs: &[Vr], values: &[f64]) -> i32 {
        unsafe { (api().set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn get_int(&self, vrs: &[Vr]) -> (i32, Vec<i32>) {
        let mut v = vec![0; vrs.len()];
        let s = unsafe { (api().get_integer)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        (s, v)
    }

    pub fn set_int(&self, vrs: &[Vr], values: &[i32]) -> i32 {
        unsafe { (api().set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn set_bool(&self, vrs: &[Vr], values: &[i32]) -> i32 {
        unsafe { (api().set_boolean)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn do_step(&self, t: f64, h: f64) -> i32 {
        unsafe { (api().do_step)(self.c, t, h, 1) }
    }

    /// `fmi2SetRealInputDerivatives` of one input, first order.
    pub fn set_derivative(&self, vr: Vr, value: f64) -> i32 {
        unsafe { (api().set_real_input_derivatives)(self.c, &vr, 1, &1, &value) }
    }

    /// A step from `t` that fails after it has computed (fmi2Discard): the
    /// base frame jumps 1 m (ten body lengths) in one step, which the next
    /// step cannot follow (it would move a free node farther than the body
    /// is large). The instance is then in stepFailed at `t + 0.01`; returns
    /// the outputs after the jump, the last good state.
    pub fn discarded_step(&self, t: f64) -> Vec<f64> {
        let vr = hydrostat_fmu::fmi::ports::VR_FRAME_BASE + 2; // base.position.z
        let z = self.reals(&[vr])[0];
        self.ok(self.set_real(&[vr], &[z + 1.0]));
        assert!(self.do_step(t, 0.01) <= WARNING, "{:?}", self.messages());
        let good = self.reals(&self.output_vrs());
        assert_eq!(
            self.do_step(t + 0.01, 0.01),
            DISCARD,
            "{:?}",
            self.messages()
        );
        good
    }

    pub fn target_vrs(&self) -> Vec<Vr> {
        (0..3 * self.n_points as u32)
            .map(|k| VR_TARGET_BASE + k)
            .collect()
    }

    pub fn output_vrs(&self) -> Vec<Vr> {
        let mut v: Vec<Vr> = (0..self.n_exciters as u32)
            .map(|j| VR_ACTIVATION_BASE + j)
            .collect();
        v.extend((0..3 * self.n_points as u32).map(|k| VR_MARKER_BASE + k));
        v.push(VR_TRACKING_ERROR);
        v
    }

    /// Sets the elongation targets for time t (and their velocities when
    /// `derivatives`).
    pub fn set_targets(&self, t: f64, derivatives: bool) {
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
    pub fn run(&self, t0: f64, n: usize, h: f64, derivatives: bool) -> Vec<Vec<u64>> {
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

    pub fn get_state(&self) -> State {
        let mut s: State = null_mut();
        self.ok(unsafe { (api().get_fmu_state)(self.c, &mut s) });
        assert!(!s.is_null());
        s
    }

    pub fn serialize(&self, s: State) -> Vec<u8> {
        let mut n = 0usize;
        self.ok(unsafe { (api().serialized_fmu_state_size)(self.c, s, &mut n) });
        let mut buf = vec![0u8; n];
        self.ok(unsafe {
            (api().serialize_fmu_state)(self.c, s, buf.as_mut_ptr() as *mut c_char, n)
        });
        buf
    }

    pub fn deserialize(&self, bytes: &[u8]) -> (i32, State) {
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

    pub fn free_state(&self, mut s: State) {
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
pub fn targets(rest: &[[f64; 3]], t: f64) -> (Vec<f64>, Vec<f64>) {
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
