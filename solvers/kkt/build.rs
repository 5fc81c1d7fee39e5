//! Compiles the small C wrapper over Debian's sequential MUMPS (dmumps_c),
//! whose headers and library come with libmumps-seq-dev (a dependency of
//! coinor-libipopt-dev, which .ci/run installs).
fn main() {
    println!("cargo:rerun-if-changed=src/mumps.c");
    cc::Build::new()
        .file("src/mumps.c")
        .include("/usr/include/mumps_seq")
        .opt_level(2)
        .compile("kkt_mumps");
    println!("cargo:rustc-link-lib=dmumps_seq");
}
