// Records the git revision for result.json. With `--features lammps` it also
// finds Debian's liblammps, generates the C API bindings with bindgen and
// compiles gepdem's LAMMPS styles (src/engine/lammps/*.cpp) with cc. With
// `--features liggghts` it finds Debian's libliggghts and compiles the
// LIGGGHTS shim (src/engine/liggghts/gepdem_liggghts.cpp) for the worker binary only.

fn main() {
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=GEPDEM_GIT_REV={rev}");
    println!("cargo:rerun-if-changed=.git/HEAD");
    // A commit moves the branch, not HEAD: watch the branch HEAD names too.
    if let Some(branch) =
        std::fs::read_to_string(".git/HEAD").ok().and_then(|h| h.strip_prefix("ref: ").map(|r| r.trim().to_string()))
    {
        println!("cargo:rerun-if-changed=.git/{branch}");
    }
    #[cfg(feature = "lammps")]
    lammps::build();
    #[cfg(feature = "liggghts")]
    liggghts::build();
}

#[cfg(feature = "liggghts")]
mod liggghts {
    use std::path::{Path, PathBuf};

    const PACKAGES: &str = "liggghts libliggghts-dev libopenmpi-dev";
    const MPI_INCLUDE: &str = "/usr/lib/x86_64-linux-gnu/openmpi/include";
    /// The only binary that may link libliggghts (see Cargo.toml).
    const WORKER: &str = "gepdem-liggghts-worker";

    fn fail(what: &str) -> ! {
        eprintln!(
            "\nerror: the `liggghts` feature needs {what}.\n  Install Debian's LIGGGHTS:\n    \
             apt-get install {PACKAGES}\n  or build without `--features liggghts`.\n"
        );
        std::process::exit(1);
    }

    /// Debian ships no pkg-config file for LIGGGHTS: look where the package puts
    /// it, unless LIGGGHTS_LIB_DIR / LIGGGHTS_INCLUDE_DIR say otherwise.
    fn locate(var: &str, default: &str, file: &str, what: &str) -> PathBuf {
        println!("cargo:rerun-if-env-changed={var}");
        let dir = std::env::var_os(var).map(PathBuf::from).unwrap_or_else(|| PathBuf::from(default));
        if !dir.join(file).exists() {
            fail(&format!("{what} ({} not found; set {var} if it is elsewhere)", dir.join(file).display()));
        }
        dir
    }

    pub fn build() {
        let lib_dir = locate("LIGGGHTS_LIB_DIR", "/usr/lib/x86_64-linux-gnu", "libliggghts.so", "libliggghts");
        let include = locate("LIGGGHTS_INCLUDE_DIR", "/usr/include/liggghts", "fix_external.h", "the LIGGGHTS headers");
        if !Path::new(MPI_INCLUDE).join("mpi.h").exists() {
            fail("Open MPI's headers (libopenmpi-dev)");
        }
        let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
        // cargo_metadata(false): cc would otherwise link the shim into every
        // target of the package, the gepdem binary (and liblammps) included.
        cc::Build::new()
            .cpp(true)
            .std("c++11")
            .file("src/engine/liggghts/gepdem_liggghts.cpp")
            .include(&include)
            .include(MPI_INCLUDE)
            .define("OMPI_SKIP_MPICXX", "1")
            .warnings(false)
            .cargo_metadata(false)
            .compile("gepdem_liggghts_shim");
        for arg in [
            format!("-L{}", out.display()),
            "-lgepdem_liggghts_shim".to_string(),
            format!("-L{}", lib_dir.display()),
            format!("-Wl,-rpath,{}", lib_dir.display()),
            "-lliggghts".to_string(),
            "-lmpi".to_string(),
            "-lstdc++".to_string(),
        ] {
            println!("cargo:rustc-link-arg-bin={WORKER}={arg}");
        }
        println!("cargo:rerun-if-changed=src/engine/liggghts/gepdem_liggghts.cpp");
    }
}

#[cfg(feature = "lammps")]
mod lammps {
    const PACKAGES: &str = "liblammps-dev lammps libclang-dev libfmt-dev openmpi-bin libopenmpi-dev";
    const MPI_INCLUDE: &str = "/usr/lib/x86_64-linux-gnu/openmpi/include";

    fn fail(what: &str) -> ! {
        eprintln!(
            "\nerror: the `lammps` feature needs {what}.\n  Install Debian's LAMMPS and its build dependencies:\n    \
             apt-get install {PACKAGES}\n  or build without `--features lammps` for the native engine only.\n"
        );
        std::process::exit(1);
    }

    pub fn build() {
        let lib = pkg_config::Config::new()
            .probe("liblammps")
            .unwrap_or_else(|e| fail(&format!("the pkg-config module `liblammps` ({e})")));
        let lammps_headers = std::path::Path::new("/usr/include/lammps");
        if !lammps_headers.join("bond.h").exists() {
            fail("the LAMMPS C++ headers in /usr/include/lammps");
        }
        if !std::path::Path::new("/usr/include/fmt/format.h").exists() {
            fail("the fmt headers (libfmt-dev)");
        }
        if !std::path::Path::new(MPI_INCLUDE).join("mpi.h").exists() {
            fail("Open MPI's headers (libopenmpi-dev)");
        }
        let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap());
        let bindings = bindgen::Builder::default()
            .header("/usr/include/lammps/library.h")
            .clang_arg("-DLAMMPS_SMALLBIG")
            .clang_arg(format!("-I{MPI_INCLUDE}"))
            .allowlist_function("lammps_.*")
            .generate()
            .unwrap_or_else(|e| fail(&format!("bindgen to read <lammps/library.h> ({e}); is libclang-dev installed?")));
        bindings.write_to_file(out.join("lammps_bindings.rs")).expect("write bindings");

        let mut styles = cc::Build::new();
        styles
            .cpp(true)
            .std("c++17")
            .file("src/engine/lammps/gepdem_styles.cpp")
            .include(lammps_headers)
            .include(MPI_INCLUDE)
            .define("LAMMPS_SMALLBIG", None)
            .define("OMPI_SKIP_MPICXX", "1")
            .warnings(false);
        styles.compile("gepdem_lammps_styles");
        for path in &lib.link_paths {
            println!("cargo:rustc-link-search=native={}", path.display());
        }
        println!("cargo:rustc-link-lib=dylib=lammps");
        println!("cargo:rustc-link-lib=dylib=mpi");
        println!("cargo:rerun-if-changed=src/engine/lammps/gepdem_styles.cpp");
        println!("cargo:rerun-if-changed=src/engine/lammps/gepdem_law.h");
        println!("cargo:rerun-if-changed=src/engine/lammps/fmt_compat.h");
    }
}
