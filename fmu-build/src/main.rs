//! `fmu-build`: packages the FMUs of `fmu-build/fmus.json`.
//!
//! ```text
//! cargo run --release -p fmu-build                      # build all FMUs into dist/
//! cargo run --release -p fmu-build -- build --out DIR   # … into DIR
//! cargo run -p fmu-build -- generate-tentacle           # write models/tentacle/tentacle.json
//! cargo run -p fmu-build -- generate-tongue             # convert models/tongue/source/ into models/tongue/*.json
//! cargo run -p fmu-build -- write-model-descriptions    # regenerate modelDescription/<fmu>/modelDescription.xml
//! cargo run --release -p fmu-build -- custom CONFIG     # a custom FMU (own targets, exciters) into dist/ (see custom.rs)
//! ```
//!
//! `build` validates every model first (a bad model stops it with the item
//! that is wrong), builds the shared library with `cargo build --release
//! --lib -p hydrostat-fmu -p fmu-build` ([`LIBRARY_BUILD`]), and writes `dist/<name>.fmu` (relative to the
//! repository root unless `--out` is given). Each FMU is a zip archive:
//!
//! ```text
//! modelDescription.xml
//! binaries/linux64/<name>.so      the crate's cdylib, renamed to the modelIdentifier
//! resources/fmu.json              name, model file, exciter mode, target set
//! resources/model.json            the model file
//! documentation/index.html        the model, its variables and how to drive it
//! ```
//!
//! The catalogue's `hinges` (rigid bodies on a hinge: `jaw.fmu`) are
//! packaged the same way, with `resources/fmu.json` = `{"kind": "hinge",
//! …}` and the hinge file as `resources/model.json`; its `systems` become
//! `dist/<name>.ssp` (`SystemStructure.ssd` plus the two FMUs under
//! `resources/`, see `ssp.rs`).
//!
//! Options of `build`: `--out DIR`, `--only NAME` (repeatable), `--lib PATH`
//! (package this library instead of building one), `--root DIR` (the
//! repository root; default: the one this binary was built from).

mod custom;
mod docs;
mod ssp;

use hydrostat_fmu::fmi::{
    model_description, Catalogue, CatalogueEntry, FmuDefinition, HingeDefinition, HingeEntry,
    SystemEntry,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const CATALOGUE: &str = "fmu-build/fmus.json";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu-build: error: {e}");
            ExitCode::FAILURE
        }
    }
}

struct Options {
    root: PathBuf,
    out: Option<PathBuf>,
    only: Vec<String>,
    lib: Option<PathBuf>,
}

fn parse(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        root: Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .expect("fmu-build is inside the workspace")
            .to_path_buf(),
        out: None,
        only: Vec::new(),
        lib: None,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{name} needs a value"))
        };
        match a.as_str() {
            "--root" => o.root = PathBuf::from(value("--root")?),
            "--out" => o.out = Some(PathBuf::from(value("--out")?)),
            "--only" => o.only.push(value("--only")?),
            "--lib" => o.lib = Some(PathBuf::from(value("--lib")?)),
            other => return Err(format!("unknown option {other:?}\n{USAGE}")),
        }
    }
    Ok(o)
}

const USAGE: &str =
    "usage: fmu-build [build] [--out DIR] [--only NAME]... [--lib PATH] [--root DIR]
       fmu-build generate-tentacle [--out FILE] [--root DIR]
       fmu-build generate-tongue [--root DIR]
       fmu-build write-model-descriptions [--root DIR]
       fmu-build custom CONFIG.json [--out DIR] [--lib PATH] [--root DIR]";

fn run(args: &[String]) -> Result<(), String> {
    let (command, rest) = match args.first().map(String::as_str) {
        Some("-h" | "--help" | "help") => {
            println!("{USAGE}");
            return Ok(());
        }
        Some(c) if !c.starts_with("--") => (c, &args[1..]),
        _ => ("build", args),
    };
    if command == "custom" {
        return custom::command(rest);
    }
    let o = parse(rest)?;
    match command {
        "build" => build(&o),
        "generate-tentacle" => generate_tentacle(&o),
        "generate-tongue" => generate_tongue(&o),
        "write-model-descriptions" => write_model_descriptions(&o),
        other => Err(format!("unknown command {other:?}\n{USAGE}")),
    }
}

fn generate_tentacle(o: &Options) -> Result<(), String> {
    let path = o
        .out
        .clone()
        .unwrap_or_else(|| o.root.join("models/tentacle/tentacle.json"));
    let text = hydrostat_fmu::model::tentacle::tentacle().to_json();
    write_file(&path, text.as_bytes())?;
    println!("wrote {}", path.display());
    Ok(())
}

/// Converts `models/tongue/source/` into the checked-in tongue model files.
fn generate_tongue(o: &Options) -> Result<(), String> {
    for path in hydrostat_fmu::model::tongue::write_models(&o.root.join("models/tongue"))? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// The catalogue's entries (all, or those of `--only`), each with its
/// model text and built definition. Any invalid model is an error.
fn catalogue(o: &Options) -> Result<Catalogue, String> {
    let cat_path = o.root.join(CATALOGUE);
    let text = std::fs::read_to_string(&cat_path)
        .map_err(|e| format!("cannot read {}: {e}", cat_path.display()))?;
    Catalogue::from_json(&text).map_err(|e| format!("{}: {e}", cat_path.display()))
}

/// The catalogue's hinge FMUs (all, or those of `--only`), each with its
/// hinge file text and definition.
fn load_hinges(o: &Options) -> Result<Vec<(HingeEntry, String, HingeDefinition)>, String> {
    let mut out = Vec::new();
    for entry in catalogue(o)?.hinges {
        if !o.only.is_empty() && !o.only.contains(&entry.name) {
            continue;
        }
        let path = o.root.join(&entry.model_source);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "FMU {:?}: cannot read the hinge file {}: {e}",
                entry.name,
                path.display()
            )
        })?;
        let def = HingeDefinition::from_json(entry.config(), &text).map_err(|e| {
            format!(
                "FMU {:?}: the hinge file {} is invalid: {e}",
                entry.name,
                path.display()
            )
        })?;
        out.push((entry, text, def));
    }
    Ok(out)
}

fn load_all(o: &Options) -> Result<Vec<(CatalogueEntry, String, FmuDefinition)>, String> {
    let cat_path = o.root.join(CATALOGUE);
    let cat = catalogue(o)?;
    for name in &o.only {
        if !cat.fmus.iter().any(|e| &e.name == name)
            && !cat.hinges.iter().any(|e| &e.name == name)
            && !cat.systems.iter().any(|e| &e.name == name)
        {
            return Err(format!(
                "--only {name:?}: no such FMU in {}",
                cat_path.display()
            ));
        }
    }
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for entry in cat.fmus {
        if !o.only.is_empty() && !o.only.contains(&entry.name) {
            continue;
        }
        let path = o.root.join(&entry.model_source);
        let model = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                errors.push(format!(
                    "FMU {:?}: cannot read the model file {}: {e}",
                    entry.name,
                    path.display()
                ));
                continue;
            }
        };
        match FmuDefinition::from_json(entry.config(), &model) {
            Ok(def) => out.push((entry, model, def)),
            Err(e) => errors.push(format!(
                "FMU {:?}: the model {} is invalid: {e}",
                entry.name,
                path.display()
            )),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors.join("\n"))
    }
}

fn description_path(root: &Path, name: &str) -> PathBuf {
    root.join("modelDescription")
        .join(name)
        .join("modelDescription.xml")
}

fn write_model_descriptions(o: &Options) -> Result<(), String> {
    for (entry, _, def) in load_all(o)? {
        let path = description_path(&o.root, &entry.name);
        write_file(&path, model_description(&def).as_bytes())?;
        println!("wrote {}", path.display());
    }
    for (entry, _, def) in load_hinges(o)? {
        let path = description_path(&o.root, &entry.name);
        write_file(&path, def.model_description().as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn platform() -> (&'static str, &'static str, &'static str) {
    // (FMI platform folder, library file name of cargo, extension)
    if cfg!(target_os = "windows") {
        ("win64", "hydrostat_fmu.dll", "dll")
    } else if cfg!(target_os = "macos") {
        ("darwin64", "libhydrostat_fmu.dylib", "dylib")
    } else {
        ("linux64", "libhydrostat_fmu.so", "so")
    }
}

fn target_dir(root: &Path) -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(&cargo)
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .current_dir(root)
        .output()
        .map_err(|e| format!("cannot run {cargo} metadata: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("cargo metadata output: {e}"))?;
    v["target_directory"]
        .as_str()
        .map(PathBuf::from)
        .ok_or_else(|| "cargo metadata has no target_directory".into())
}

/// The arguments of the shared library's build. fmu-build is selected
/// too, so that cargo resolves the dependencies' features as for
/// `cargo run --release -p fmu-build`: for hydrostat-fmu alone it resolves
/// fewer (`syn` without the `extra-traits` that fmu-build's `zip` asks
/// for), and that rebuilt `syn` and every crate built with its macros
/// (faer, nalgebra, clarabel, the library: 1 min 10 s of a fresh CI run)
/// right after `cargo run` had built them, and the next `cargo run` built
/// them back (34 and 64 s for the two custom-FMU builds of the fmpy
/// tests; 0.6 s now).
const LIBRARY_BUILD: [&str; 7] = [
    "build",
    "--release",
    "--lib",
    "-p",
    "hydrostat-fmu",
    "-p",
    "fmu-build",
];

fn build_library(root: &Path) -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let command = format!("cargo {}", LIBRARY_BUILD.join(" "));
    println!("building the shared library: {command}");
    let status = Command::new(&cargo)
        .args(LIBRARY_BUILD)
        .current_dir(root)
        .status()
        .map_err(|e| format!("cannot run {cargo}: {e}"))?;
    if !status.success() {
        return Err(format!("{command} failed ({status})"));
    }
    let lib = target_dir(root)?.join("release").join(platform().1);
    if !lib.is_file() {
        return Err(format!("the build did not produce {}", lib.display()));
    }
    Ok(lib)
}

fn build(o: &Options) -> Result<(), String> {
    // validate every model before spending time on the build
    let fmus = load_all(o)?;
    let hinges = load_hinges(o)?;
    let systems: Vec<SystemEntry> = catalogue(o)?
        .systems
        .into_iter()
        .filter(|s| o.only.is_empty() || o.only.contains(&s.name))
        .collect();
    for sys in &systems {
        let h = hinges.iter().find(|h| h.0.name == sys.hinge);
        let t = fmus.iter().find(|t| t.0.name == sys.tissue);
        match (h, t) {
            (Some(h), Some(t)) => ssp::check(sys, &h.2, &t.2)?,
            _ => {
                return Err(format!(
                "system {:?} needs the FMUs {:?} and {:?} in the same build (add them to --only)",
                sys.name, sys.hinge, sys.tissue
            ))
            }
        }
    }
    let binary = library(o)?;
    let out_dir = o.out.clone().unwrap_or_else(|| o.root.join("dist"));
    for (entry, model_text, def) in &fmus {
        let checked_in = description_path(&o.root, &entry.name);
        if std::fs::read_to_string(&checked_in).ok().as_deref()
            != Some(model_description(def).as_str())
        {
            eprintln!(
                "fmu-build: warning: {} is missing or stale; run `cargo run -p fmu-build -- write-model-descriptions`",
                checked_in.display()
            );
        }
        let mut extra_docs = Vec::new();
        if let Some(doc) = &entry.documentation {
            let p = o.root.join(doc);
            let text = std::fs::read(&p).map_err(|e| {
                format!(
                    "FMU {:?}: cannot read documentation {}: {e}",
                    entry.name,
                    p.display()
                )
            })?;
            extra_docs.push((doc_file_name(&p), text));
        }
        package(&out_dir, def, model_text, &binary, &extra_docs)?;
    }
    for (entry, text, def) in &hinges {
        let checked_in = description_path(&o.root, &entry.name);
        if std::fs::read_to_string(&checked_in).ok().as_deref()
            != Some(def.model_description().as_str())
        {
            eprintln!(
                "fmu-build: warning: {} is missing or stale; run `cargo run -p fmu-build -- write-model-descriptions`",
                checked_in.display()
            );
        }
        let mut files: Vec<(String, Vec<u8>, u32)> = vec![
            (
                "modelDescription.xml".into(),
                def.model_description().into_bytes(),
                0o644,
            ),
            (
                format!("binaries/{}/{}.{}", platform().0, entry.name, platform().2),
                binary.clone(),
                0o755,
            ),
            (
                "resources/fmu.json".into(),
                def.config.to_json().into_bytes(),
                0o644,
            ),
            (
                "resources/model.json".into(),
                text.clone().into_bytes(),
                0o644,
            ),
            (
                "documentation/index.html".into(),
                docs::hinge_index_html(def).into_bytes(),
                0o644,
            ),
        ];
        if let Some(doc) = &entry.documentation {
            let p = o.root.join(doc);
            let bytes = std::fs::read(&p).map_err(|e| {
                format!(
                    "FMU {:?}: cannot read documentation {}: {e}",
                    entry.name,
                    p.display()
                )
            })?;
            files.push((format!("documentation/{}", doc_file_name(&p)), bytes, 0o644));
        }
        std::fs::create_dir_all(&out_dir)
            .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
        let path = out_dir.join(format!("{}.fmu", entry.name));
        write_zip(&path, &files)?;
        println!(
            "wrote {} (hinge {:?}, {} variables, GUID {})",
            path.display(),
            def.hinge.name,
            def.variables.variables.len(),
            def.guid
        );
    }
    for sys in &systems {
        let mut files = vec![(
            "SystemStructure.ssd".to_string(),
            ssp::ssd(sys).into_bytes(),
            0o644,
        )];
        for comp in [&sys.hinge, &sys.tissue] {
            let p = out_dir.join(format!("{comp}.fmu"));
            let bytes =
                std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
            files.push((format!("resources/{comp}.fmu"), bytes, 0o644));
        }
        let path = out_dir.join(format!("{}.ssp", sys.name));
        write_zip(&path, &files)?;
        println!("wrote {} ({} + {})", path.display(), sys.hinge, sys.tissue);
    }
    Ok(())
}

/// The bytes of the shared library to package: `--lib`, or a fresh
/// build ([`LIBRARY_BUILD`]).
fn library(o: &Options) -> Result<Vec<u8>, String> {
    let lib = match &o.lib {
        Some(l) => l.clone(),
        None => build_library(&o.root)?,
    };
    std::fs::read(&lib).map_err(|e| format!("cannot read the library {}: {e}", lib.display()))
}

/// The name under `documentation/` of an extra documentation file.
fn doc_file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "README.md".into())
}

/// Writes `out_dir/<name>.fmu` for a built definition: its generated
/// `modelDescription.xml`, the library under the modelIdentifier's name,
/// `resources/fmu.json` and `resources/model.json` (`model_text`), the
/// generated `documentation/index.html` and `extra_docs` (file name under
/// `documentation/`, bytes).
fn package(
    out_dir: &Path,
    def: &FmuDefinition,
    model_text: &str,
    binary: &[u8],
    extra_docs: &[(String, Vec<u8>)],
) -> Result<PathBuf, String> {
    let name = &def.config.name;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let mut files: Vec<(String, Vec<u8>, u32)> = vec![
        (
            "modelDescription.xml".into(),
            model_description(def).into_bytes(),
            0o644,
        ),
        (
            format!("binaries/{}/{name}.{}", platform().0, platform().2),
            binary.to_vec(),
            0o755,
        ),
        (
            "resources/fmu.json".into(),
            def.config.to_json().into_bytes(),
            0o644,
        ),
        (
            "resources/model.json".into(),
            model_text.as_bytes().to_vec(),
            0o644,
        ),
        (
            "documentation/index.html".into(),
            docs::index_html(def).into_bytes(),
            0o644,
        ),
    ];
    for (file, text) in extra_docs {
        files.push((format!("documentation/{file}"), text.clone(), 0o644));
    }
    let path = out_dir.join(format!("{name}.fmu"));
    write_zip(&path, &files)?;
    println!(
        "wrote {} ({} exciters, {} variables, GUID {})",
        path.display(),
        def.model.n_exciters(),
        def.variables.variables.len(),
        def.guid
    );
    Ok(path)
}

/// A zip with forward-slash paths, deflated, with a fixed timestamp (so the
/// same inputs give the same archive).
fn write_zip(path: &Path, files: &[(String, Vec<u8>, u32)]) -> Result<(), String> {
    use zip::write::SimpleFileOptions;
    let tmp = path.with_extension("part");
    let f =
        std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut z = zip::ZipWriter::new(f);
    for (name, data, mode) in files {
        debug_assert!(!name.contains('\\'));
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::DEFAULT)
            .unix_permissions(*mode);
        z.start_file(name.as_str(), options)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        z.write_all(data)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    z.finish().map_err(|e| format!("{}: {e}", path.display()))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| format!("cannot move {} to {}: {e}", tmp.display(), path.display()))
}

fn write_file(path: &Path, data: &[u8]) -> Result<(), String> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    std::fs::write(path, data).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Opens a built FMU; checks that its entries are exactly the standard
    /// ones of FMU `name` plus `extra`; returns the archive.
    pub(crate) fn open_fmu(
        path: &Path,
        name: &str,
        extra: &[&str],
    ) -> zip::ZipArchive<std::fs::File> {
        let mut z = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
        let mut names: Vec<String> = (0..z.len())
            .map(|i| z.by_index(i).unwrap().name().unwrap().to_string())
            .collect();
        names.sort();
        let mut expected: Vec<String> = [
            "documentation/index.html",
            "modelDescription.xml",
            "resources/fmu.json",
            "resources/model.json",
        ]
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect();
        expected.push(format!("binaries/{}/{name}.{}", platform().0, platform().2));
        expected.sort();
        assert_eq!(names, expected);
        z
    }

    /// The text of an entry.
    pub(crate) fn read_entry(z: &mut zip::ZipArchive<std::fs::File>, entry: &str) -> String {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut z.by_name(entry).unwrap(), &mut text).unwrap();
        text
    }

    fn temp_root(tag: &str) -> PathBuf {
        let root =
            std::env::temp_dir().join(format!("fmu-build test {tag} {}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(root.join("fmu-build")).unwrap();
        std::fs::create_dir_all(root.join("models")).unwrap();
        std::fs::write(
            root.join(CATALOGUE),
            r#"{"fmus": [{"name": "t", "model_source": "models/t.json", "exciters": "file", "target_set": "tip"}]}"#,
        )
        .unwrap();
        root
    }

    fn options(root: &Path) -> Options {
        Options {
            root: root.to_path_buf(),
            out: Some(root.join("dist")),
            only: Vec::new(),
            lib: None,
        }
    }

    #[test]
    fn an_invalid_model_stops_the_build_with_the_bad_item() {
        let root = temp_root("invalid");
        let mut file = hydrostat_fmu::model::tentacle::tentacle();
        file.fibres[7].max_force = -1.0;
        std::fs::write(root.join("models/t.json"), file.to_json()).unwrap();
        let e = match build(&options(&root)) {
            Err(e) => e,
            Ok(()) => panic!("built an FMU from an invalid model"),
        };
        assert!(
            e.contains("FMU \"t\"") && e.contains("fibre 7") && e.contains("max_force"),
            "{e}"
        );
        std::fs::write(root.join("models/t.json"), "{").unwrap();
        let e = load_all(&options(&root)).err().unwrap();
        assert!(
            e.contains("models/t.json") && e.contains("not valid"),
            "{e}"
        );
        std::fs::remove_file(root.join("models/t.json")).unwrap();
        let e = load_all(&options(&root)).err().unwrap();
        assert!(e.contains("cannot read the model file"), "{e}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn packages_an_fmu_with_forward_slash_paths() {
        let root = temp_root("zip");
        std::fs::write(
            root.join("models/t.json"),
            hydrostat_fmu::model::tentacle::tentacle().to_json(),
        )
        .unwrap();
        let lib = root.join("fake.so");
        std::fs::write(&lib, b"not really a library").unwrap();
        let mut o = options(&root);
        o.lib = Some(lib);
        build(&o).unwrap();
        let mut z = open_fmu(&root.join("dist/t.fmu"), "t", &[]);
        let text = read_entry(&mut z, "resources/fmu.json");
        assert!(text.contains("\"model\": \"model.json\""), "{text}");
        let _ = std::fs::remove_dir_all(&root);
    }
}
