//! The markers of a measured window: `firmware/plugin/wcet.c` counts the
//! instructions between a call of [`wcet_start`] and one of [`wcet_end`]. Their
//! symbols are the markers, so both stay out of line and unmangled. Shared with
//! `bench/microflow`, which is counted the same way.

/// Start of a measured window. Never inlined, so its address is a marker.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn wcet_start() {
    // SAFETY: a `nop`; the asm's default memory clobber keeps the measured
    // code from moving across the call.
    unsafe { core::arch::asm!("nop") };
}

/// End of a measured window; its body differs from [`wcet_start`] so that
/// the two are never merged.
#[unsafe(no_mangle)]
#[inline(never)]
pub extern "C" fn wcet_end() {
    // SAFETY: as in `wcet_start`.
    unsafe { core::arch::asm!("nop", "nop") };
}
