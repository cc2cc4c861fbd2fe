//! monitor-core on a Cortex-M4F: replays the recorded scenario of
//! [`scenes`] through the shipped point [`model`], then the sweeping robot's
//! scenes through the shipped [`sweeping`] model, and prints every decision
//! over semihosting, in the format of [`scenario`].
//!
//! The models are `models/point.rs` and `models/sweeping.rs` as codegen
//! writes them from their `.mfnl` bundles, the files a user flashes, so the
//! numbers measured here are those of the shipped models. Both monitors share
//! one [`FwMonitor`] type, so one [`mfnlc_fw_step`] measures both robots.
//!
//! Runs on QEMU's `mps2-an386` (`firmware/run-qemu.sh`) and, unchanged except
//! for `memory.x`, on a real Cortex-M4F board with a debugger attached.
//!
//! # Measurements
//! - Every step runs between the markers [`wcet_start`] and [`wcet_end`], which
//!   the QEMU plugin in `firmware/plugin/` uses to count the instructions of one
//!   step. Window 0 brackets nothing (the marker overhead), window 1 one
//!   Lyapunov evaluation of the point model (one candidate), windows 2.. the
//!   scenario's steps in order, the point scenes first.
//! - The DWT cycle counter is read around every step and printed; it reads 0
//!   on QEMU 7.2, and gives real cycles on hardware.
//! - The stack below the step's caller is painted before every step and
//!   scanned after it: the high-water mark of `step` in bytes.
//!
//! Measurement lines start with `# ` and are not part of the decisions.
#![no_std]
#![no_main]

mod markers;
#[path = "../../models/point.rs"]
mod model;
mod scenario;
#[path = "generated/scenes.rs"]
mod scenes;
#[path = "../../models/sweeping.rs"]
mod sweeping;

use core::panic::PanicInfo;

use cortex_m::peripheral::{DWT, Peripherals};
use cortex_m_rt::{ExceptionFrame, entry, exception};
use cortex_m_semihosting::debug::{self, EXIT_FAILURE, EXIT_SUCCESS};
use cortex_m_semihosting::hio;
use markers::{wcet_end, wcet_start};
use monitor_core::bundle::Provenance;
use monitor_core::{StepInput, StepOutput};
use scenario::{FwMonitor, Line, Probe};

// The scenario's observation widths are the models', goal vector aside.
const _: () =
    assert!(model::OBSERVATION.len() == monitor_core::qmlp::GOAL_DIMS + scenario::INTRINSIC);
const _: () = assert!(
    sweeping::OBSERVATION.len() == monitor_core::qmlp::GOAL_DIMS + scenario::SWEEPING_INTRINSIC
);

/// One monitor step: the root of the no-panic call-graph check and of the
/// static stack bound (`firmware/scripts/fwtool.py`).
#[unsafe(no_mangle)]
#[inline(never)]
pub fn mfnlc_fw_step(monitor: &mut FwMonitor<'_>, input: &StepInput<'_>) -> StepOutput {
    monitor.step(input)
}

/// Painted stack below the measured call, in bytes.
const PAINT_BYTES: usize = 32 * 1024;
/// Left untouched just below the painter's own stack pointer.
const PAINT_GAP: usize = 64;
const PAINT: u32 = 0xC0FF_EE55;

unsafe extern "C" {
    /// End of `.bss` (cortex-m-rt's linker script): the stack must not grow below it.
    static __sheap: u32;
}

/// Paints `[sp − PAINT_GAP − PAINT_BYTES, sp − PAINT_GAP)` and returns its
/// lowest address.
#[inline(never)]
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let top = sp - PAINT_GAP;
    let floor = core::ptr::addr_of!(__sheap) as usize;
    let bottom = top.saturating_sub(PAINT_BYTES).max(floor.next_multiple_of(4));
    let mut p = bottom;
    while p < top {
        // SAFETY: the words lie between the end of .bss and below this
        // function's own frame: unused stack, and no interrupt is enabled.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    bottom
}

/// Bytes of stack used below `sp` since [`paint_stack`] painted from `bottom`.
fn stack_used(bottom: usize, sp: usize) -> usize {
    let mut p = bottom;
    // SAFETY: the same words `paint_stack` wrote, all below the current frame.
    while p < sp && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    sp.saturating_sub(p)
}

struct Firmware {
    out: Option<hio::HostStream>,
    window: u32,
    stack_max: usize,
}

impl Firmware {
    fn write(&mut self, bytes: &[u8]) {
        if let Some(out) = self.out.as_mut() {
            let _ = out.write_all(bytes);
        }
    }

    /// A `# ` measurement line.
    fn note(&mut self, line: &mut Line) {
        let bytes = line.finish();
        self.write(b"# ");
        self.write(bytes);
    }
}

impl Probe for Firmware {
    fn step(&mut self, monitor: &mut FwMonitor<'_>, input: &StepInput<'_>) -> StepOutput {
        let bottom = paint_stack();
        let sp = cortex_m::register::msp::read() as usize;
        let t0 = DWT::cycle_count();
        wcet_start();
        let out = mfnlc_fw_step(core::hint::black_box(monitor), core::hint::black_box(input));
        wcet_end();
        let cycles = DWT::cycle_count().wrapping_sub(t0);
        let used = stack_used(bottom, sp);
        self.stack_max = self.stack_max.max(used);
        let mut line = Line::new();
        line.text("window ").dec(self.window).text(" stack=").dec(used as u32);
        line.text(" dwt_cycles=").dec(cycles);
        self.note(&mut line);
        self.window += 1;
        out
    }

    fn line(&mut self, line: &[u8]) {
        self.write(line);
    }
}

/// Window 0 (markers only) and window 1 (one Lyapunov evaluation).
fn calibration_windows(fw: &mut Firmware) {
    wcet_start();
    wcet_end();
    let lyapunov = &model::MODEL.lyapunov;
    let mut partial = monitor_core::Partial::<{ scenario::WIDTH }>::default();
    lyapunov.first_layer_partial(&[3i8; scenario::INTRINSIC], &mut partial);
    let mut scratch = monitor_core::Scratch::<{ scenario::WIDTH }>::default();
    let mut v = [0.0f32; 1];
    wcet_start();
    lyapunov.eval_with_partial(
        core::hint::black_box(&partial),
        core::hint::black_box([5, -7]),
        &mut scratch,
        &mut v,
    );
    wcet_end();
    let mut line = Line::new();
    line.text("calibration v=").hex(core::hint::black_box(v)[0].to_bits());
    fw.note(&mut line);
    fw.window = 2;
}

/// Which model the measurements that follow are of: its robot and training run.
fn model_line(fw: &mut Firmware, robot: &str, trained: &Provenance<'_>) {
    let mut line = Line::new();
    line.text("model ").text(robot).text(" commit=").text(trained.commit);
    line.text(" by=").text(trained.created_by);
    fw.note(&mut line);
}

#[entry]
fn main() -> ! {
    if let Some(mut p) = Peripherals::take() {
        p.DCB.enable_trace();
        p.DWT.enable_cycle_counter();
    }
    let mut fw = Firmware { out: hio::hstdout().ok(), window: 0, stack_max: 0 };
    fw.write(b"# mfnlc-firmware: monitor-core replay on Cortex-M4F\n");
    model_line(&mut fw, model::ROBOT, &model::PROVENANCE);
    calibration_windows(&mut fw);
    scenario::replay(&model::MODEL, scenes::SEARCH, &scenes::SCENES, &mut fw);
    model_line(&mut fw, sweeping::ROBOT, &sweeping::PROVENANCE);
    scenario::replay(&sweeping::MODEL, scenes::SWEEPING_SEARCH, &scenes::SWEEPING_SCENES, &mut fw);
    let mut line = Line::new();
    line.text("stack_max=").dec(fw.stack_max as u32);
    fw.note(&mut line);
    debug::exit(EXIT_SUCCESS);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &PanicInfo<'_>) -> ! {
    if let Ok(mut out) = hio::hstdout() {
        let mut line = Line::new();
        line.text("PANIC");
        if let Some(location) = info.location() {
            line.text(" at ").text(location.file()).text(":").dec(location.line());
        }
        let _ = out.write_all(line.finish());
    }
    debug::exit(EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    if let Ok(mut out) = hio::hstdout() {
        let mut line = Line::new();
        line.text("HARDFAULT pc=").hex(frame.pc());
        let _ = out.write_all(line.finish());
    }
    debug::exit(EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    if let Ok(mut out) = hio::hstdout() {
        let mut line = Line::new();
        line.text("UNEXPECTED IRQ ").dec(irqn as u32);
        let _ = out.write_all(line.finish());
    }
    debug::exit(EXIT_FAILURE);
}
