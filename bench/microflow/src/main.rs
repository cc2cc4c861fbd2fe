//! The shipped point model's V (14→64→64→1), converted to int8 TFLite by
//! `convert.py`, run by microflow between the firmware's markers
//! `wcet_start` / `wcet_end`, so `firmware/plugin/wcet.c` counts it.
//!
//! Window 0 brackets nothing (the marker overhead), window 1 one
//! `predict_quantized` (int8 input, f32 output: what the firmware's window 1
//! measures), window 2 one `predict` (f32 input, quantized by microflow).
//! Then every case of `cases.rs` is evaluated outside any window and printed
//! as `# case <i> <microflow V> <float V> <TFLite V>`, f32 bits in hex, so that
//! no float formatting is linked.
#![no_std]
#![no_main]

#[path = "../cases.rs"]
mod cases;

use core::fmt::Write;
use core::hint::black_box;
use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::debug::{self, EXIT_FAILURE, EXIT_SUCCESS};
use cortex_m_semihosting::hio;
use microflow::buffer::Buffer2D;
use microflow::model;

#[model("v_int8.tflite")]
struct V;

#[path = "../../../firmware/src/markers.rs"]
mod markers;
use markers::{wcet_end, wcet_start};

fn quantized(case: usize) -> Buffer2D<i8, 1, 14> {
    Buffer2D::from_row_slice(&cases::CASES[case].0)
}

#[entry]
fn main() -> ! {
    let mut out = hio::hstdout().ok();
    let mut say = |args: core::fmt::Arguments<'_>| {
        if let Some(o) = out.as_mut() {
            let _ = o.write_fmt(args);
        }
    };
    say(format_args!("# microflow-v: point V by microflow 0.1.3 on Cortex-M4F\n"));

    wcet_start();
    wcet_end();

    let q = black_box(quantized(0));
    wcet_start();
    let v_q = V::predict_quantized(q);
    wcet_end();

    // The same input dequantized, so that `predict` quantizes it back.
    let f =
        black_box(q.map(|x| (f32::from(x) - f32::from(cases::INPUT_ZERO)) * cases::INPUT_SCALE));
    wcet_start();
    let v_f = V::predict(f);
    wcet_end();
    say(format_args!(
        "# window1 {:08x} window2 {:08x}\n",
        black_box(v_q)[0].to_bits(),
        black_box(v_f)[0].to_bits()
    ));

    for (i, case) in cases::CASES.iter().enumerate() {
        let v = V::predict_quantized(black_box(quantized(i)))[0];
        say(format_args!(
            "# case {i} {:08x} {:08x} {:08x}\n",
            v.to_bits(),
            case.1.to_bits(),
            case.2.to_bits()
        ));
    }
    say(format_args!("# max_error {:08x}\n", cases::MAX_ERROR.to_bits()));
    debug::exit(EXIT_SUCCESS);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    debug::exit(EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
