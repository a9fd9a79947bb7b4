// Records the git revision for result.json. With `--features lammps` it also
// finds Debian's liblammps, generates the C API bindings with bindgen and
// compiles gepdem's LAMMPS styles (src/engine/lammps/*.cpp) with cc.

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
    #[cfg(feature = "lammps")]
    lammps::build();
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
