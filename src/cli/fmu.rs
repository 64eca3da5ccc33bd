//! `rig-sim fmu build`: the FMU of a config, as one zip: `modelDescription.xml` (written from
//! the config), `binaries/x86_64-linux/rig_sim.so` (the library the workspace builds) and
//! `resources/config.toml` (the config text the library reads at instantiation).

use super::args::FmuBuildArgs;
use crate::config::{DEFAULT_PATH, RigConfig};
use crate::fmu::MODEL_IDENTIFIER;
use crate::fmu::description::model_description;
use anyhow::Context;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The library's file name as cargo builds it.
const LIBRARY: &str = "librig_sim_fmu.so";

pub fn build(a: &FmuBuildArgs) -> anyhow::Result<()> {
    if !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        anyhow::bail!(
            "rig-sim fmu build: only x86_64 Linux binaries are bundled (binaries/x86_64-linux)"
        );
    }
    let config_path = a.config.clone().or_else(|| {
        Path::new(DEFAULT_PATH)
            .exists()
            .then(|| PathBuf::from(DEFAULT_PATH))
    });
    // The FMU carries the file's text (its comments with it); without a file, the empty
    // text: the built-in defaults.
    let text = match &config_path {
        Some(p) => std::fs::read_to_string(p)
            .with_context(|| format!("cannot read config file {}", p.display()))?,
        None => String::new(),
    };
    let config = RigConfig::parse(
        &text,
        config_path.as_deref().unwrap_or(Path::new("(defaults)")),
    )?;
    let library = match &a.library {
        Some(l) => l.clone(),
        None => std::env::current_exe()
            .context("cannot find this executable's directory")?
            .with_file_name(LIBRARY),
    };
    let binary = std::fs::read(&library).with_context(|| format!("cannot read the FMU's library {}: build it with `cargo build --release -p rig-sim -p rig-sim-fmu`, or name it with --library", library.display()))?;
    let description = model_description(&config, &text, 1.0 / config.realtime.rate_hz);
    let file = std::fs::File::create(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), description.as_bytes()),
        (
            format!("binaries/x86_64-linux/{MODEL_IDENTIFIER}.so"),
            &binary,
        ),
        ("resources/config.toml".into(), text.as_bytes()),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)
            .and_then(|()| zip.write_all(bytes).map_err(Into::into))
            .with_context(|| format!("cannot write {name} into {}", a.out.display()))?;
    }
    zip.finish()
        .with_context(|| format!("cannot finish {}", a.out.display()))?;
    eprintln!(
        "rig-sim: wrote {} (config {}, library {})",
        a.out.display(),
        config_path.map_or("built-in defaults".into(), |p| p.display().to_string()),
        library.display()
    );
    Ok(())
}
