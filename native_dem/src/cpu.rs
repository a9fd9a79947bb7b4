//! What this CPU can run beyond its architecture's baseline: the step, the
//! energy sum and the packing each have a copy compiled for AVX2, with the
//! same bits as the portable one (no fused multiply-add either way).

/// Whether this CPU has AVX2.
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}
