//! What code made a result: the git revision the binary was built from and
//! a hash of the running binary itself. Run caches key on it, so a run made
//! by other code (an older build, or uncommitted changes) is never reused.

use std::path::Path;
use std::sync::OnceLock;

/// "<git revision>-<16 hex digits of the binary's hash>" for this process.
pub fn code_revision() -> &'static str {
    static REVISION: OnceLock<String> = OnceLock::new();
    REVISION.get_or_init(|| std::env::current_exe().map_or_else(|_| of_binary(Path::new("")), |p| of_binary(&p)))
}

/// The same for the gepdem binary at `path` (a hash of 0 when it cannot be read).
pub fn of_binary(path: &Path) -> String {
    let hash = std::fs::read(path).map_or(0, |bytes| fnv1a(&bytes));
    format!("{}-{hash:016x}", env!("GEPDEM_GIT_REV"))
}

/// FNV-1a over 8-byte words (the tail byte by byte): fast enough for a
/// binary of tens of megabytes, and stable across runs and machines.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in words.by_ref() {
        h = (h ^ u64::from_le_bytes(w.try_into().expect("8 bytes"))).wrapping_mul(0x0100_0000_01b3);
    }
    for &b in words.remainder() {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_revision_is_stable_within_a_process_and_names_the_build() {
        let r = super::code_revision();
        assert_eq!(r, super::code_revision());
        assert!(r.starts_with(env!("GEPDEM_GIT_REV")) && r.len() > 17, "{r}");
        assert_ne!(super::fnv1a(b"12345678a"), super::fnv1a(b"12345678b"));
    }
}
