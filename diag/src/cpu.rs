//! The instructions a binary was compiled for against the CPU it runs on.
//!
//! The workspace compiles for the building machine's CPU (`.cargo/config.toml`). A binary
//! copied to another machine, or a `target/` directory reused after the machine's (virtual)
//! CPU changed (cargo's fingerprint records `target-cpu=native`, not the CPU it meant), would
//! die of `SIGILL` at the first instruction the CPU lacks, which may be deep in a flight (the
//! SHA instructions of a signed link, say). `heli-vehicle`, `heli-sim` and `heli-gcs` check
//! first and refuse to start with a message that names the instructions and the remedy.
//!
//! The CPU's extensions are read from the flags of `/proc/cpuinfo` (what the kernel enables;
//! `std::arch::is_x86_feature_detected!` cannot say: it answers `true` for every extension the
//! binary was compiled with). Without that file (not Linux) there is no check, and only the
//! extensions listed here are checked. The check is itself compiled for the building CPU:
//! on a CPU without AVX a binary built for AVX may die in it before it can say why.

/// The x86-64 extensions checked, each as (`target_feature` name, `/proc/cpuinfo` flag,
/// whether this binary was compiled to use it): one list, so the three cannot drift apart.
/// Extensions LLVM may emit on its own when enabled; left out are those that compiled code
/// uses only through intrinsics (xsave, rdrand, …) and those recent kernels alone name
/// (avx512fp16, avxvnni, sha512), which would be refused wrongly under an older kernel.
#[cfg(target_arch = "x86_64")]
macro_rules! checked {
    ($(($feature:tt, $flag:literal)),* $(,)?) => {
        [$(($feature, $flag, cfg!(target_feature = $feature))),*]
    };
}

#[cfg(target_arch = "x86_64")]
const CHECKED: [(&str, &str, bool); 34] = checked!(
    ("sse3", "pni"),
    ("ssse3", "ssse3"),
    ("sse4.1", "sse4_1"),
    ("sse4.2", "sse4_2"),
    ("cmpxchg16b", "cx16"),
    ("popcnt", "popcnt"),
    ("pclmulqdq", "pclmulqdq"),
    ("aes", "aes"),
    ("avx", "avx"),
    ("avx2", "avx2"),
    ("fma", "fma"),
    ("f16c", "f16c"),
    ("bmi1", "bmi1"),
    ("bmi2", "bmi2"),
    ("lzcnt", "abm"),
    ("movbe", "movbe"),
    ("adx", "adx"),
    ("sha", "sha_ni"),
    ("gfni", "gfni"),
    ("vaes", "vaes"),
    ("vpclmulqdq", "vpclmulqdq"),
    ("avx512f", "avx512f"),
    ("avx512cd", "avx512cd"),
    ("avx512bw", "avx512bw"),
    ("avx512dq", "avx512dq"),
    ("avx512vl", "avx512vl"),
    ("avx512ifma", "avx512ifma"),
    ("avx512vbmi", "avx512vbmi"),
    ("avx512vbmi2", "avx512_vbmi2"),
    ("avx512vnni", "avx512_vnni"),
    ("avx512bitalg", "avx512_bitalg"),
    ("avx512vpopcntdq", "avx512_vpopcntdq"),
    ("avx512bf16", "avx512_bf16"),
    ("avx512vp2intersect", "avx512_vp2intersect"),
);

/// Elsewhere nothing is checked.
#[cfg(not(target_arch = "x86_64"))]
const CHECKED: [(&str, &str, bool); 0] = [];

/// The extensions named in `compiled` (`target_feature` names) whose flag is missing from the
/// first `flags` line of `cpuinfo` (the text of `/proc/cpuinfo`); none when it has no such line.
pub fn missing<'a>(compiled: &[&'a str], cpuinfo: &str) -> Vec<&'a str> {
    let Some(flags) = cpuinfo.lines().find_map(|l| {
        let (key, value) = l.split_once(':')?;
        (key.trim() == "flags").then_some(value)
    }) else {
        return Vec::new();
    };
    let has = |flag: &str| flags.split_whitespace().any(|f| f == flag);
    compiled
        .iter()
        .copied()
        .filter(|feature| {
            CHECKED
                .iter()
                .find(|(name, _, _)| name == feature)
                .is_some_and(|(_, flag, _)| !has(flag))
        })
        .collect()
}

/// The extensions this binary was compiled for that this CPU lacks (empty: fine, or nothing to
/// check against).
pub fn missing_here() -> Vec<&'static str> {
    let compiled: Vec<&str> = CHECKED
        .iter()
        .filter_map(|&(name, _, on)| on.then_some(name))
        .collect();
    // A portable build uses none of them: nothing to read.
    if compiled.is_empty() {
        return compiled;
    }
    match std::fs::read_to_string("/proc/cpuinfo") {
        Ok(text) => missing(&compiled, &text),
        Err(_) => Vec::new(),
    }
}

/// The refusal for the `missing` extensions (empty: none).
pub fn refusal(program: &str, missing: &[&str]) -> Option<String> {
    (!missing.is_empty()).then(|| {
        format!(
            "{program}: error: this binary was compiled for a CPU with {} and this CPU lacks \
             them: rebuild it here (`cargo clean && cargo build --release`; .cargo/config.toml \
             compiles for the building machine's CPU), or build a portable one with \
             RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release --target-dir \
             target/portable",
            missing.join(", ")
        )
    })
}

/// Refuse to start on a CPU without the instructions this binary was compiled for: prints
/// [`refusal`] on stderr and returns the failure status; `None`: run on.
pub fn guard(program: &str) -> Option<std::process::ExitCode> {
    let message = refusal(program, &missing_here())?;
    eprintln!("{message}");
    Some(std::process::ExitCode::FAILURE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_building_machine_has_what_it_compiled_for() {
        // Tests run where they were built: nothing may be missing.
        assert_eq!(missing_here(), Vec::<&str>::new());
        assert_eq!(guard("test"), None);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn missing_extensions_are_read_from_the_cpu_flags() {
        let flags = "fpu sse sse2 pni ssse3 fma sse4_1 sse4_2 popcnt aes avx f16c abm bmi1 \
                     avx2 bmi2 adx sha_ni";
        // Two processors, and Intel's "vmx flags" line (which is not the flags line).
        let zen2 = format!(
            "processor\t: 0\nvmx flags\t: vnmi avx512f\nflags\t\t: {flags}\nbugs\t\t: \
             sysret_ss_attrs\n\nprocessor\t: 1\nflags\t\t: {flags}\n"
        );
        let zen2 = zen2.as_str();
        let compiled = ["avx2", "fma", "sha", "lzcnt", "avx512f", "avx512vl"];
        assert_eq!(missing(&compiled, zen2), ["avx512f", "avx512vl"]);
        let without_sha = zen2.replace(" sha_ni", "");
        assert_eq!(
            missing(&compiled, &without_sha),
            ["sha", "avx512f", "avx512vl"]
        );
        // No flags line (another kernel, an emulator): nothing to check against.
        assert_eq!(missing(&compiled, "processor\t: 0\n"), Vec::<&str>::new());
        // An extension the table does not know is not guessed at.
        assert_eq!(missing(&["avx10"], zen2), Vec::<&str>::new());
    }

    #[test]
    fn a_missing_extension_is_named_with_the_remedy() {
        assert_eq!(refusal("heli-sim", &[]), None);
        let m = refusal("heli-sim", &["avx2", "sha"]).unwrap_or_default();
        assert!(m.starts_with("heli-sim: error:"), "{m}");
        assert!(m.contains("avx2, sha"), "{m}");
        assert!(
            m.contains("cargo clean") && m.contains("target-cpu=x86-64"),
            "{m}"
        );
    }
}
