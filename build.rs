//! Compiles every `shaders/*.comp` to SPIR-V 1.3 with glslangValidator, twice, and embeds both
//! modules: as written (naga validates and reflects it) and optimised for size with glslang's
//! `-Os` (the driver compiles it). The optimised module is about half the size, and lavapipe,
//! which translates every pipeline variant from SPIR-V anew, creates its pipelines in about half
//! the time; naga's validator rejects some of the optimiser's output, hence the two.
//!
//! SPIR-V 1.3 (`--target-env vulkan1.1`) on purpose: naga's SPIR-V reader, which reflects the
//! bindings, rejects the `OpCopyLogical` glslang emits for struct copies from SPIR-V 1.4 on.
//!
//! First it writes `constants.glsl`, the shaders' copy of `src/glsl_constants.rs`, into OUT_DIR/glsl.
//! Last it reflects every plain module with naga (`src/gpu/reflect.rs`, the library's own code)
//! and embeds each interface as JSON, so that no process parses or validates SPIR-V to make a
//! pipeline: that took 10–30 ms of a cold `exact` render on lavapipe, up to 260 when the host was
//! busy, on the threads that create its pipelines.

use std::env;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The shared constants (the crate compiles the same file as `beamseg::glsl_constants`).
#[allow(dead_code)]
#[path = "src/glsl_constants.rs"]
mod glsl_constants;

/// The shaders' reflection (the crate compiles the same file as `gpu::reflect`).
#[allow(dead_code)]
#[path = "src/gpu/reflect.rs"]
mod reflect;

fn main() {
    let root = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let shader_dir = root.join("shaders");
    println!("cargo:rerun-if-changed={}", shader_dir.display());
    let include_dir = shader_dir.join("include");
    if include_dir.is_dir() {
        println!("cargo:rerun-if-changed={}", include_dir.display());
        for entry in read_sorted(&include_dir) {
            println!("cargo:rerun-if-changed={}", entry.display());
        }
    }

    // The header of shared constants, generated here so that no shader states them itself.
    println!("cargo:rerun-if-changed={}", root.join("src/glsl_constants.rs").display());
    let generated_dir = out.join("glsl");
    fs::create_dir_all(&generated_dir).expect("OUT_DIR is writable");
    fs::write(generated_dir.join("constants.glsl"), glsl_constants::glsl_header())
        .expect("OUT_DIR is writable");

    let glslang = env::var("GLSLANG_VALIDATOR").unwrap_or_else(|_| "glslangValidator".into());
    let mut table = String::from(
        "/// Compiled compute shaders: (name, SPIR-V as written, SPIR-V optimised for size).\n\
         pub static SHADERS: &[(&str, &[u8], &[u8])] = &[\n",
    );
    let mut interfaces = String::from(
        "/// The interface of every compiled compute shader, reflected from its plain module by\n\
         /// naga at build time: (name, `ShaderInterface` as JSON).\n\
         pub static INTERFACES: &[(&str, &str)] = &[\n",
    );
    let mut failures = Vec::new();
    for src in read_sorted(&shader_dir) {
        if src.extension().and_then(|e| e.to_str()) != Some("comp") {
            continue;
        }
        println!("cargo:rerun-if-changed={}", src.display());
        let name = src.file_stem().and_then(|s| s.to_str()).expect("shader names are UTF-8").to_owned();
        let spv = out.join(format!("{name}.spv"));
        let opt = out.join(format!("{name}.opt.spv"));
        let compile = |flags: &[&str], to: &Path| {
            Command::new(&glslang)
                .args(flags)
                .arg("--target-env")
                .arg("vulkan1.1")
                .arg("-I".to_owned() + &include_dir.display().to_string())
                .arg("-I".to_owned() + &generated_dir.display().to_string())
                .arg("-o")
                .arg(to)
                .arg(&src)
                .output()
        };
        let result =
            compile(&[], &spv).and_then(|o| if o.status.success() { compile(&["-Os"], &opt) } else { Ok(o) });
        match result {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                panic!(
                    "`{glslang}` not found: beamseg compiles its shaders with glslang. \
                     Install the Debian package `glslang-tools` (apt-get install glslang-tools), \
                     or point GLSLANG_VALIDATOR at the binary."
                );
            }
            Err(e) => panic!("could not run `{glslang}` on {}: {e}", src.display()),
            Ok(o) if !o.status.success() => {
                failures.push(format!(
                    "{}:\n{}{}",
                    src.display(),
                    String::from_utf8_lossy(&o.stdout),
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
            Ok(_) => {
                let bytes = fs::read(&spv).unwrap_or_else(|e| panic!("cannot read {}: {e}", spv.display()));
                match reflect::reflect(&name, &bytes) {
                    Ok((interface, _)) => {
                        let json = serde_json::to_string(&interface).expect("an interface is plain data");
                        writeln!(interfaces, "    ({name:?}, {json:?}),")
                            .expect("writing to a String cannot fail");
                    }
                    Err(e) => failures.push(format!("{}: {e}", src.display())),
                }
                let (spv, opt) = (spv.display().to_string(), opt.display().to_string());
                writeln!(table, "    ({name:?}, include_bytes!({spv:?}), include_bytes!({opt:?})),")
                    .expect("writing to a String cannot fail");
            }
        }
    }
    if !failures.is_empty() {
        panic!("shader compilation failed:\n{}", failures.join("\n"));
    }
    table.push_str("];\n");
    interfaces.push_str("];\n");
    table.push_str(&interfaces);
    fs::write(out.join("shaders.rs"), table).expect("OUT_DIR is writable");
}

fn read_sorted(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}
