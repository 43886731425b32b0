//! The FMU's `resources/` folder, found from `fmuResourceLocation`.
//!
//! Masters pass a URI: `file:///abs/path`, `file:/abs/path` or
//! `file://localhost/abs/path`, percent-encoded (fmpy passes e.g.
//! `file:///home/ann/my%20models/tongue/resources`). A trailing slash is
//! optional. For convenience a plain absolute path is accepted too. Other
//! schemes and remote hosts are refused.

#![forbid(unsafe_code)]

use super::config::{FmuConfig, CONFIG_FILE};
use super::definition::FmuDefinition;
use std::path::{Path, PathBuf};

/// Decodes `%XX` escapes into bytes.
pub fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok());
            let v = hex
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| {
                    format!(
                        "invalid percent escape {:?} at byte {i}",
                        String::from_utf8_lossy(&b[i..(i + 3).min(b.len())])
                    )
                })?;
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Ok(out)
}

#[cfg(unix)]
fn path_from_bytes(bytes: Vec<u8>) -> Result<PathBuf, String> {
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

#[cfg(not(unix))]
fn path_from_bytes(bytes: Vec<u8>) -> Result<PathBuf, String> {
    String::from_utf8(bytes)
        .map(PathBuf::from)
        .map_err(|_| "the decoded path is not UTF-8".to_string())
}

/// The local folder an `fmuResourceLocation` names.
pub fn resource_dir(location: &str) -> Result<PathBuf, String> {
    let loc = location.trim();
    if loc.is_empty() {
        return Err("fmuResourceLocation is empty".into());
    }
    let lower = loc.to_ascii_lowercase();
    let path = if lower.starts_with("file:") {
        let rest = &loc[5..];
        if let Some(after) = rest.strip_prefix("//") {
            // authority: empty or localhost
            let (host, path) = match after.find('/') {
                Some(k) => (&after[..k], &after[k..]),
                None => (after, ""),
            };
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Err(format!("fmuResourceLocation {location:?} names the remote host {host:?}: only local files are supported"));
            }
            if path.is_empty() {
                return Err(format!("fmuResourceLocation {location:?} has no path"));
            }
            path
        } else if rest.starts_with('/') {
            rest
        } else {
            return Err(format!(
                "fmuResourceLocation {location:?} is not an absolute file URI"
            ));
        }
    } else if loc.contains("://") {
        return Err(format!(
            "fmuResourceLocation {location:?}: only file: URIs are supported"
        ));
    } else if Path::new(loc).is_absolute() {
        return Ok(PathBuf::from(loc));
    } else {
        return Err(format!(
            "fmuResourceLocation {location:?} is neither a file: URI nor an absolute path"
        ));
    };
    // drop a query or fragment
    let path = path.split(['?', '#']).next().unwrap_or(path);
    let mut bytes =
        percent_decode(path).map_err(|e| format!("fmuResourceLocation {location:?}: {e}"))?;
    // file:///C:/dir on Windows
    if cfg!(windows) && bytes.len() >= 3 && bytes[0] == b'/' && bytes[2] == b':' {
        bytes.remove(0);
    }
    path_from_bytes(bytes)
}

/// Largest resource file an FMU reads: 64 MiB (the tongue's model file is
/// 0.46 MB; a model a hundred times larger would take minutes a step).
pub const MAX_RESOURCE_BYTES: u64 = 64 << 20;

/// A resource file's text: only a regular file (a device, a FIFO or a
/// folder could block or never end) of at most [`MAX_RESOURCE_BYTES`].
/// The error says why, without the path.
pub fn read_resource(path: &Path) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > MAX_RESOURCE_BYTES {
        return Err(format!(
            "{} bytes, more than the {MAX_RESOURCE_BYTES} an FMU reads",
            meta.len()
        ));
    }
    std::fs::read_to_string(path).map_err(|e| e.to_string())
}

/// Reads `fmu.json` and the model it names from a resources folder.
pub fn load(dir: &Path) -> Result<FmuDefinition, String> {
    let config_path = dir.join(CONFIG_FILE);
    let text = read_resource(&config_path)
        .map_err(|e| format!("cannot read {}: {e}", config_path.display()))?;
    let config = FmuConfig::from_json(&text).map_err(|e| {
        format!(
            "{} is not a valid FMU configuration: {e}",
            config_path.display()
        )
    })?;
    let model_path = dir.join(&config.model);
    let model_text = read_resource(&model_path)
        .map_err(|e| format!("cannot read the model file {}: {e}", model_path.display()))?;
    FmuDefinition::from_json(config, &model_text)
        .map_err(|e| format!("model file {}: {e}", model_path.display()))
}

/// `fmi2Instantiate` before the instance: the resources folder of
/// `location`, the definition `load` reads from it, and the GUID check;
/// `identity` gives the definition's GUID and what the message calls it
/// (e.g. `model "tongue"`). Errors start with `fmi2Instantiate: `.
pub fn load_checked<D>(
    location: &str,
    guid: &str,
    load: impl FnOnce(&Path) -> Result<D, String>,
    identity: impl FnOnce(&D) -> (String, String),
) -> Result<(D, PathBuf), String> {
    let result = (|| {
        let dir = resource_dir(location)?;
        let def = load(&dir)?;
        let (own, what) = identity(&def);
        if own != guid {
            return Err(format!(
                "the GUID {guid:?} does not match this FMU's {own:?} ({what} in {}): the modelDescription.xml and the resources do not belong together",
                dir.display()
            ));
        }
        Ok((def, dir))
    })();
    result.map_err(|e| format!("fmi2Instantiate: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (adversarial review, session 16): a model file that was a
    /// link to /dev/zero was read until memory ran out, a FIFO blocked
    /// fmi2Instantiate.
    #[test]
    fn only_regular_files_are_read() {
        let dir = std::env::temp_dir().join(format!("hydrostat resources {}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("model.json");
        std::fs::write(&file, "{}").unwrap();
        assert_eq!(read_resource(&file).unwrap(), "{}");
        assert_eq!(read_resource(&dir).unwrap_err(), "not a regular file");
        #[cfg(unix)]
        {
            let link = dir.join("zero.json");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
            assert_eq!(read_resource(&link).unwrap_err(), "not a regular file");
        }
        assert!(read_resource(&dir.join("missing.json")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn uri_forms() {
        let p = |s: &str| resource_dir(s).map(|p| p.to_string_lossy().into_owned());
        assert_eq!(
            p("file:///home/ann/my%20models/tongue/resources").unwrap(),
            "/home/ann/my models/tongue/resources"
        );
        assert_eq!(p("file:/tmp/a%2Fb/").unwrap(), "/tmp/a/b/");
        assert_eq!(p("file://localhost/tmp/x").unwrap(), "/tmp/x");
        assert_eq!(p("FILE:///tmp/%C3%A9").unwrap(), "/tmp/é");
        assert_eq!(p("/plain/path").unwrap(), "/plain/path");
        assert!(p("file://server/share")
            .unwrap_err()
            .contains("remote host"));
        assert!(p("http://x/y").is_err());
        assert!(p("file:relative").is_err());
        assert!(p("file:///bad%2").unwrap_err().contains("percent"));
        assert!(p("file:///bad%zz").is_err());
        assert!(p("").is_err());
        assert!(p("relative/path").is_err());
    }

    #[test]
    fn missing_resources_name_the_path() {
        let e = match load(Path::new("/nonexistent/hydrostat")) {
            Err(e) => e,
            Ok(_) => panic!("loaded a missing folder"),
        };
        assert!(e.contains("/nonexistent/hydrostat/fmu.json"), "{e}");
    }
}
