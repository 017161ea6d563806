//! Shared harness of the FMU integration tests.
//!
//! `cargo test` does not put the cdylib where a test can rely on finding it, so the harness
//! builds it itself (`cargo build --lib -p vbi --message-format=json`, once per test binary),
//! takes the `.so` path from the `compiler-artifact` message and packs an FMU (zip) with the
//! generated `modelDescription.xml` under `CARGO_TARGET_TMPDIR`. Raw calls go through
//! `libloading` with [`Api`]; the `fmi` crate imports the packed `.fmu`.

#![allow(dead_code, non_snake_case)]

pub mod rng;

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Mutex, OnceLock};

pub use vbi::fmi2::types::{
    Fmi2CallbackFunctions, Fmi2CallbackLogger, Fmi2Component, Fmi2FmuState, Fmi2Status,
};

/// The packed test FMU.
pub struct Packed {
    /// The `.fmu` zip.
    pub fmu: PathBuf,
    /// The shared library inside an unpacked copy.
    pub so: PathBuf,
}

fn build_cdylib() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut child = Command::new(cargo)
        .args([
            "build",
            "--lib",
            "-p",
            "vbi",
            "--message-format=json-render-diagnostics",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("run cargo build");
    let mut lib = None;
    for line in BufReader::new(child.stdout.take().unwrap()).lines() {
        let line = line.unwrap();
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        if msg["reason"] == "compiler-artifact" && msg["target"]["name"] == "vbi" {
            for f in msg["filenames"].as_array().into_iter().flatten() {
                if let Some(f) = f.as_str().filter(|f| f.ends_with(".so")) {
                    lib = Some(PathBuf::from(f));
                }
            }
        }
    }
    assert!(child.wait().unwrap().success(), "cargo build --lib failed");
    lib.expect("no cdylib artifact reported by cargo")
}

/// Set by a test for a child process it starts (the valgrind tests): the directory where
/// [`packed`] packed the FMU, which the child then uses as it is instead of building and packing
/// again (under valgrind, deflating the 40 MB debug library took minutes per child).
pub const PACKED_DIR_ENV: &str = "VBI_TEST_PACKED_DIR";

/// Builds the cdylib and packs the FMU (once per test binary), or takes the FMU a parent
/// process packed ([`PACKED_DIR_ENV`]).
pub fn packed() -> &'static Packed {
    static PACKED: OnceLock<Packed> = OnceLock::new();
    PACKED.get_or_init(|| {
        if let Some(dir) = std::env::var_os(PACKED_DIR_ENV) {
            let dir = PathBuf::from(dir);
            let packed = Packed {
                fmu: dir.join("VehicleBridge.fmu"),
                so: dir.join("unpacked/binaries/linux64/VehicleBridge.so"),
            };
            assert!(
                packed.fmu.is_file() && packed.so.is_file(),
                "{PACKED_DIR_ENV}={dir:?}: no packed FMU"
            );
            return packed;
        }
        let so = build_cdylib();
        let exe = std::env::current_exe().unwrap();
        let stem = exe.file_stem().unwrap().to_string_lossy().to_string();
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fmu-{stem}"));
        let _ = std::fs::remove_dir_all(&dir);
        let bin_dir = dir.join("unpacked/binaries/linux64");
        std::fs::create_dir_all(&bin_dir).unwrap();
        let xml = ModelKind::VehicleBridge.model_description_xml().unwrap();
        std::fs::write(dir.join("unpacked/modelDescription.xml"), &xml).unwrap();
        let so_copy = bin_dir.join("VehicleBridge.so");
        std::fs::copy(&so, &so_copy).unwrap();

        let fmu = dir.join("VehicleBridge.fmu");
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
        // Stored, not deflated: deflating the 40 MB debug library took ~5 s of CPU in every
        // test binary (a debug build of the compressor).
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        zip.start_file("modelDescription.xml", opts).unwrap();
        zip.write_all(xml.as_bytes()).unwrap();
        zip.start_file("binaries/linux64/VehicleBridge.so", opts)
            .unwrap();
        zip.write_all(&std::fs::read(&so).unwrap()).unwrap();
        // The train files of TrainBridge's resources/, also in the unpacked copy: every
        // model shares this library, and a test passes `resource_uri()` to fmi2Instantiate.
        let resources = dir.join("unpacked/resources");
        std::fs::create_dir_all(&resources).unwrap();
        for (name, data) in train_resources() {
            zip.start_file(name.as_str(), opts).unwrap();
            zip.write_all(&data).unwrap();
            std::fs::write(dir.join("unpacked").join(&name), &data).unwrap();
        }
        zip.finish().unwrap();
        Packed { fmu, so: so_copy }
    })
}

/// `<Model>.fmu` of another model of the same library (its model description, the library
/// under its identifier, TrainBridge's resources), packed once per test binary beside
/// [`packed`]'s: for masters that unpack an FMU themselves (the `fmi` crate).
pub fn packed_model(kind: ModelKind) -> PathBuf {
    static PACKED: OnceLock<Mutex<Vec<(ModelKind, PathBuf)>>> = OnceLock::new();
    let mut done = PACKED.get_or_init(Default::default).lock().unwrap();
    if let Some((_, fmu)) = done.iter().find(|(k, _)| *k == kind) {
        return fmu.clone();
    }
    let so = std::fs::read(&packed().so).unwrap();
    let id = kind.identifier();
    let fmu = packed().fmu.with_file_name(format!("{id}.fmu"));
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("modelDescription.xml", opts).unwrap();
    zip.write_all(kind.model_description_xml().unwrap().as_bytes())
        .unwrap();
    zip.start_file(format!("binaries/linux64/{id}.so"), opts)
        .unwrap();
    zip.write_all(&so).unwrap();
    if kind == ModelKind::TrainBridge {
        for (name, data) in train_resources() {
            zip.start_file(name.as_str(), opts).unwrap();
            zip.write_all(&data).unwrap();
        }
    }
    zip.finish().unwrap();
    done.push((kind, fmu.clone()));
    fmu
}

/// `fmi3/<Model>.fmu`: the FMI 3.0 FMU of `kind` (its FMI 3.0 model description, the same
/// library under `binaries/x86_64-linux/`, TrainBridge's resources), packed once per test
/// binary beside [`packed`]'s.
pub fn packed_model3(kind: ModelKind) -> PathBuf {
    static PACKED: OnceLock<Mutex<Vec<(ModelKind, PathBuf)>>> = OnceLock::new();
    let mut done = PACKED.get_or_init(Default::default).lock().unwrap();
    if let Some((_, fmu)) = done.iter().find(|(k, _)| *k == kind) {
        return fmu.clone();
    }
    let so = std::fs::read(&packed().so).unwrap();
    let id = kind.identifier();
    let dir = packed().fmu.with_file_name("fmi3");
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join(format!("{id}.fmu"));
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let opts =
        zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    let xml = vbi::fmi3::model_description::model_description_xml3(kind.model_type()).unwrap();
    zip.start_file("modelDescription.xml", opts).unwrap();
    zip.write_all(xml.as_bytes()).unwrap();
    zip.start_file(format!("binaries/x86_64-linux/{id}.so"), opts)
        .unwrap();
    zip.write_all(&so).unwrap();
    if kind == ModelKind::TrainBridge {
        for (name, data) in train_resources() {
            zip.start_file(name.as_str(), opts).unwrap();
            zip.write_all(&data).unwrap();
        }
    }
    zip.finish().unwrap();
    done.push((kind, fmu.clone()));
    fmu
}

/// The files of TrainBridge's `resources/` folder (as fmu-build packs them): every file of
/// `presets/trains/`, as `("resources/<name>", bytes)`.
pub fn train_resources() -> Vec<(String, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/trains");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            (format!("resources/{name}"), std::fs::read(&p).unwrap())
        })
        .collect()
}

/// The `fmuResourceLocation` URI of the unpacked test FMU's `resources/` directory.
pub fn resource_uri() -> CString {
    let dir = packed()
        .so
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .parent()
        .unwrap();
    CString::new(format!("file://{}", dir.join("resources").display())).unwrap()
}

macro_rules! api {
    ($( $name:ident : $ty:ty; )*) => {
        /// Raw function pointers of every exported function.
        #[allow(non_snake_case)]
        pub struct Api {
            _lib: libloading::Library,
            $( pub $name: $ty, )*
        }
        impl Api {
            fn load(path: &Path) -> Api {
                // SAFETY: loading our own cdylib; its initializers are Rust's, side-effect free.
                unsafe {
                    let lib = libloading::Library::new(path).expect("dlopen the FMU");
                    $( let $name: $ty = *lib
                        .get::<$ty>(concat!(stringify!($name), "\0").as_bytes())
                        .expect(stringify!($name)); )*
                    Api { _lib: lib, $( $name, )* }
                }
            }
        }
    };
}

type C = Fmi2Component;
type S = Fmi2Status;
type Vr = u32;
api! {
    fmi2GetTypesPlatform: unsafe extern "C" fn() -> *const c_char;
    fmi2GetVersion: unsafe extern "C" fn() -> *const c_char;
    fmi2SetDebugLogging: unsafe extern "C" fn(C, c_int, usize, *const *const c_char) -> S;
    fmi2Instantiate: unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const Fmi2CallbackFunctions, c_int, c_int) -> C;
    fmi2FreeInstance: unsafe extern "C" fn(C);
    fmi2SetupExperiment: unsafe extern "C" fn(C, c_int, f64, f64, c_int, f64) -> S;
    fmi2EnterInitializationMode: unsafe extern "C" fn(C) -> S;
    fmi2ExitInitializationMode: unsafe extern "C" fn(C) -> S;
    fmi2Terminate: unsafe extern "C" fn(C) -> S;
    fmi2Reset: unsafe extern "C" fn(C) -> S;
    fmi2GetReal: unsafe extern "C" fn(C, *const Vr, usize, *mut f64) -> S;
    fmi2GetInteger: unsafe extern "C" fn(C, *const Vr, usize, *mut c_int) -> S;
    fmi2GetBoolean: unsafe extern "C" fn(C, *const Vr, usize, *mut c_int) -> S;
    fmi2GetString: unsafe extern "C" fn(C, *const Vr, usize, *mut *const c_char) -> S;
    fmi2SetReal: unsafe extern "C" fn(C, *const Vr, usize, *const f64) -> S;
    fmi2SetInteger: unsafe extern "C" fn(C, *const Vr, usize, *const c_int) -> S;
    fmi2SetBoolean: unsafe extern "C" fn(C, *const Vr, usize, *const c_int) -> S;
    fmi2SetString: unsafe extern "C" fn(C, *const Vr, usize, *const *const c_char) -> S;
    fmi2GetFMUstate: unsafe extern "C" fn(C, *mut Fmi2FmuState) -> S;
    fmi2SetFMUstate: unsafe extern "C" fn(C, Fmi2FmuState) -> S;
    fmi2FreeFMUstate: unsafe extern "C" fn(C, *mut Fmi2FmuState) -> S;
    fmi2SerializedFMUstateSize: unsafe extern "C" fn(C, Fmi2FmuState, *mut usize) -> S;
    fmi2SerializeFMUstate: unsafe extern "C" fn(C, Fmi2FmuState, *mut c_char, usize) -> S;
    fmi2DeSerializeFMUstate: unsafe extern "C" fn(C, *const c_char, usize, *mut Fmi2FmuState) -> S;
    fmi2GetDirectionalDerivative: unsafe extern "C" fn(C, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> S;
    fmi2SetRealInputDerivatives: unsafe extern "C" fn(C, *const Vr, usize, *const c_int, *const f64) -> S;
    fmi2GetRealOutputDerivatives: unsafe extern "C" fn(C, *const Vr, usize, *const c_int, *mut f64) -> S;
    fmi2DoStep: unsafe extern "C" fn(C, f64, f64, c_int) -> S;
    fmi2CancelStep: unsafe extern "C" fn(C) -> S;
    fmi2GetStatus: unsafe extern "C" fn(C, c_int, *mut S) -> S;
    fmi2GetRealStatus: unsafe extern "C" fn(C, c_int, *mut f64) -> S;
    fmi2GetIntegerStatus: unsafe extern "C" fn(C, c_int, *mut c_int) -> S;
    fmi2GetBooleanStatus: unsafe extern "C" fn(C, c_int, *mut c_int) -> S;
    fmi2GetStringStatus: unsafe extern "C" fn(C, c_int, *mut *const c_char) -> S;
    fmi2SetTime: unsafe extern "C" fn(C, f64) -> S;
    fmi2SetContinuousStates: unsafe extern "C" fn(C, *const f64, usize) -> S;
    fmi2EnterEventMode: unsafe extern "C" fn(C) -> S;
    fmi2NewDiscreteStates: unsafe extern "C" fn(C, *mut vbi::fmi2::types::Fmi2EventInfo) -> S;
    fmi2EnterContinuousTimeMode: unsafe extern "C" fn(C) -> S;
    fmi2CompletedIntegratorStep: unsafe extern "C" fn(C, c_int, *mut c_int, *mut c_int) -> S;
    fmi2GetDerivatives: unsafe extern "C" fn(C, *mut f64, usize) -> S;
    fmi2GetEventIndicators: unsafe extern "C" fn(C, *mut f64, usize) -> S;
    fmi2GetContinuousStates: unsafe extern "C" fn(C, *mut f64, usize) -> S;
    fmi2GetNominalsOfContinuousStates: unsafe extern "C" fn(C, *mut f64, usize) -> S;
}

/// The raw API of the packed FMU's shared library.
pub fn api() -> &'static Api {
    static API: OnceLock<Api> = OnceLock::new();
    API.get_or_init(|| Api::load(&packed().so))
}

/// One logged message.
#[derive(Clone, Debug)]
pub struct Entry {
    pub instance: String,
    pub status: i32,
    pub category: String,
    pub message: String,
}

/// Messages received by [`record`]; the component environment points to one of these.
#[derive(Default)]
pub struct Log(pub Mutex<Vec<Entry>>);

unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        "<null>".into()
    } else {
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// A logger for the FMU's `"%s"` calls. Stable Rust cannot define a C-variadic function, so this
/// takes the single `%s` argument as a sixth fixed parameter; on the x86-64 and AArch64 Linux
/// calling conventions the first variadic argument of this pointer type is passed in the same
/// register as a sixth fixed one.
unsafe extern "C" fn record(
    env: *mut c_void,
    instance: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    // No panics here: unwinding out of an extern "C" function aborts.
    let format = unsafe { text(format) };
    let mut message = unsafe { text(arg) };
    if format != "%s" {
        message = format!("BAD FORMAT {format:?}: {message}");
    }
    let e = Entry {
        instance: unsafe { text(instance) },
        status: status as i32,
        category: unsafe { text(category) },
        message,
    };
    if std::env::var_os("VBI_TEST_VERBOSE").is_some() {
        eprintln!(
            "[{}] {:?} {}: {}",
            e.instance, status, e.category, e.message
        );
    }
    if let Ok(mut entries) = log.0.lock() {
        entries.push(e);
    }
}

/// The recording logger as the FMI logger type.
pub fn recording_logger() -> Fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        *mut c_void,
        *const c_char,
        Fmi2Status,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    // SAFETY: see `record`: the same arguments arrive in the same registers.
    unsafe { std::mem::transmute::<Fixed, Fmi2CallbackLogger>(record as Fixed) }
}

/// Callbacks with the recording logger writing into `log` (which must outlive them).
pub fn recording_callbacks(log: &Log) -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        logger: Some(recording_logger()),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}

/// The outputs of Vehicle2DOF, in value-reference order.
pub const VEHICLE_OUTPUTS: [&str; 8] = [
    "Q1",
    "Q2",
    "x_rear",
    "x_front",
    "u",
    "theta",
    "u_rate",
    "theta_rate",
];

/// The model's GUID.
pub fn guid() -> CString {
    CString::new(ModelKind::VehicleBridge.guid().unwrap()).unwrap()
}

/// Value reference of a variable, from the table.
pub fn vr(name: &str) -> u32 {
    vr_of(ModelKind::VehicleBridge, name)
}

/// Value references of every output, in table order.
pub fn output_vrs() -> Vec<u32> {
    vbi::models::vehicle_bridge::OutputId::ALL
        .iter()
        .map(|&o| vbi::models::vehicle_bridge::VarId::Output(o).vr())
        .collect()
}

/// An instance called through the raw API, with its own recorded log.
pub struct Raw {
    pub api: &'static Api,
    pub c: Fmi2Component,
    pub log: Box<Log>,
    pub callbacks: Box<Fmi2CallbackFunctions>,
}

impl Raw {
    /// Instantiates a Co-Simulation instance with the right GUID.
    pub fn new(name: &str) -> Raw {
        Raw::try_new(name, 1, &guid(), true).expect("fmi2Instantiate returned null")
    }

    /// Instantiates with the given type and GUID; `Err(log)` if the FMU returned null.
    pub fn try_new(
        name: &str,
        fmu_type: c_int,
        guid: &CStr,
        logging_on: bool,
    ) -> Result<Raw, Vec<Entry>> {
        let api = api();
        let log = Box::new(Log::default());
        let callbacks = Box::new(recording_callbacks(&log));
        let name = CString::new(name).unwrap();
        let resources = resource_uri();
        let c = unsafe {
            (api.fmi2Instantiate)(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks,
                0,
                logging_on as c_int,
            )
        };
        if c.is_null() {
            Err(log.0.lock().unwrap().clone())
        } else {
            Ok(Raw {
                api,
                c,
                log,
                callbacks,
            })
        }
    }

    /// Setup (with optional stop time), enter and exit initialization mode; panics on failure.
    pub fn init(&mut self, stop: Option<f64>) {
        unsafe {
            assert_eq!(
                (self.api.fmi2SetupExperiment)(
                    self.c,
                    0,
                    0.0,
                    0.0,
                    stop.is_some() as c_int,
                    stop.unwrap_or(0.0)
                ),
                Fmi2Status::Ok
            );
            assert_eq!(
                (self.api.fmi2EnterInitializationMode)(self.c),
                Fmi2Status::Ok
            );
            assert_eq!(
                (self.api.fmi2ExitInitializationMode)(self.c),
                Fmi2Status::Ok,
                "{:?}",
                self.messages()
            );
        }
    }

    /// fmi2SetupExperiment (t = 0, no stop time) and fmi2EnterInitializationMode, which must
    /// succeed; returns the status of fmi2ExitInitializationMode (for refused parameters).
    pub fn exit_init_status(&self) -> Fmi2Status {
        unsafe {
            assert_eq!(
                (self.api.fmi2SetupExperiment)(self.c, 0, 0.0, 0.0, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!(
                (self.api.fmi2EnterInitializationMode)(self.c),
                Fmi2Status::Ok
            );
            (self.api.fmi2ExitInitializationMode)(self.c)
        }
    }

    pub fn get_real(&self, vrs: &[u32]) -> Result<Vec<f64>, Fmi2Status> {
        let mut v = vec![0.0; vrs.len()];
        let s = unsafe { (self.api.fmi2GetReal)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        if s == Fmi2Status::Ok {
            Ok(v)
        } else {
            Err(s)
        }
    }

    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Fmi2Status {
        unsafe { (self.api.fmi2SetReal)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn do_step(&self, t: f64, h: f64) -> Fmi2Status {
        unsafe { (self.api.fmi2DoStep)(self.c, t, h, 0) }
    }

    pub fn outputs(&self) -> Vec<f64> {
        self.get_real(&output_vrs()).expect("fmi2GetReal outputs")
    }

    pub fn messages(&self) -> Vec<Entry> {
        self.log.0.lock().unwrap().clone()
    }

    /// The last message, or an empty string.
    pub fn last_message(&self) -> String {
        self.messages()
            .last()
            .map(|e| e.message.clone())
            .unwrap_or_default()
    }

    pub fn clear_log(&self) {
        self.log.0.lock().unwrap().clear();
    }
}

impl Drop for Raw {
    fn drop(&mut self) {
        unsafe { (self.api.fmi2FreeInstance)(self.c) };
    }
}

// ----- Bridge and Vehicle2DOF (the same shared library, chosen by the GUID) -----

/// The models of the registry by name, for tests that know what each one does.
/// [`ModelKind::ALL`] must list every entry of `vbi::models::REGISTRY` (checked by
/// `model_kinds_cover_the_registry` in tests/fmu_model_description.rs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ModelKind {
    VehicleBridge,
    Bridge,
    Vehicle2DOF,
    TrainBridge,
}

impl ModelKind {
    /// Every model, in registry order.
    pub const ALL: [ModelKind; 4] = [
        ModelKind::VehicleBridge,
        ModelKind::Bridge,
        ModelKind::Vehicle2DOF,
        ModelKind::TrainBridge,
    ];

    /// `modelIdentifier`.
    pub fn identifier(self) -> &'static str {
        match self {
            ModelKind::VehicleBridge => "VehicleBridge",
            ModelKind::Bridge => "Bridge",
            ModelKind::Vehicle2DOF => "Vehicle2DOF",
            ModelKind::TrainBridge => "TrainBridge",
        }
    }

    /// Whether the model has inputs (the halves `Bridge` and `Vehicle2DOF`).
    pub fn has_inputs(self) -> bool {
        matches!(self, ModelKind::Bridge | ModelKind::Vehicle2DOF)
    }

    /// The registry entry.
    pub fn model_type(self) -> &'static vbi::fmi2::ModelType {
        vbi::models::by_identifier(self.identifier())
            .unwrap_or_else(|| panic!("{} is not in the registry", self.identifier()))
    }

    /// The instantiation token.
    pub fn guid(self) -> Result<&'static str, String> {
        self.model_type().guid()
    }

    /// The variable table.
    pub fn table(self) -> Vec<vbi::fmi2::model::Variable> {
        (self.model_type().variables)().unwrap()
    }

    /// `modelDescription.xml`.
    pub fn model_description_xml(self) -> Result<String, String> {
        vbi::fmi2::model_description_xml(self.model_type())
    }

    /// The committed model description, relative to the workspace root.
    pub fn committed_path(self) -> String {
        self.model_type().committed_path()
    }
}

/// The GUID of `kind`.
pub fn guid_of(kind: ModelKind) -> CString {
    CString::new(kind.guid().unwrap()).unwrap()
}

/// Value reference of a variable of `kind` (Bridge or Vehicle2DOF), from its table.
pub fn vr_of(kind: ModelKind, name: &str) -> u32 {
    // The table is built on each call; the tests look names up at every step
    // (hardening_threads: most of its time in a debug build), so keep one copy per model.
    static TABLES: [OnceLock<Vec<(String, u32)>>; ModelKind::ALL.len()] =
        [const { OnceLock::new() }; ModelKind::ALL.len()];
    let k = ModelKind::ALL.iter().position(|&m| m == kind).unwrap();
    TABLES[k]
        .get_or_init(|| kind.table().into_iter().map(|v| (v.name, v.vr)).collect())
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no variable {name} in {kind:?}"))
        .1
}

impl Raw {
    /// Instantiates `kind` through the shared library's raw API.
    pub fn new_model(name: &str, kind: ModelKind) -> Raw {
        Raw::try_new(name, 1, &guid_of(kind), true).expect("fmi2Instantiate returned null")
    }

    /// fmi2SetRealInputDerivatives.
    pub fn set_input_derivatives(
        &self,
        vrs: &[u32],
        orders: &[c_int],
        values: &[f64],
    ) -> Fmi2Status {
        unsafe {
            (self.api.fmi2SetRealInputDerivatives)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                values.as_ptr(),
            )
        }
    }

    /// fmi2GetRealOutputDerivatives.
    pub fn output_derivatives(
        &self,
        vrs: &[u32],
        orders: &[c_int],
    ) -> Result<Vec<f64>, Fmi2Status> {
        let mut v = vec![0.0; vrs.len()];
        let s = unsafe {
            (self.api.fmi2GetRealOutputDerivatives)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                v.as_mut_ptr(),
            )
        };
        if s == Fmi2Status::Ok {
            Ok(v)
        } else {
            Err(s)
        }
    }

    /// Serializes the current FMU state and returns its bytes (the state is freed).
    pub fn serialized_state(&self) -> Vec<u8> {
        unsafe {
            let mut st: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!((self.api.fmi2GetFMUstate)(self.c, &mut st), Fmi2Status::Ok);
            let mut size = 0;
            assert_eq!(
                (self.api.fmi2SerializedFMUstateSize)(self.c, st, &mut size),
                Fmi2Status::Ok
            );
            let mut bytes = vec![0u8; size];
            assert_eq!(
                (self.api.fmi2SerializeFMUstate)(
                    self.c,
                    st,
                    bytes.as_mut_ptr() as *mut c_char,
                    size
                ),
                Fmi2Status::Ok
            );
            assert_eq!((self.api.fmi2FreeFMUstate)(self.c, &mut st), Fmi2Status::Ok);
            bytes
        }
    }

    /// Deserializes `bytes` and sets the state; returns the status of the first failing call.
    pub fn restore_serialized(&self, bytes: &[u8]) -> Fmi2Status {
        unsafe {
            let mut st: Fmi2FmuState = std::ptr::null_mut();
            let s = (self.api.fmi2DeSerializeFMUstate)(
                self.c,
                bytes.as_ptr() as *const c_char,
                bytes.len(),
                &mut st,
            );
            if s != Fmi2Status::Ok {
                return s;
            }
            let s = (self.api.fmi2SetFMUstate)(self.c, st);
            (self.api.fmi2FreeFMUstate)(self.c, &mut st);
            s
        }
    }
}
