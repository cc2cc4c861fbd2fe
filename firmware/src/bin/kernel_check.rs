//! The Cortex-M DSP kernel against the portable one, on the target.
//!
//! The replay exercises `kernel::matvec_i8` and `kernel::matvec2_i8` only on
//! the point model's shapes (64 columns, aligned rows). This program runs
//! both against `kernel::portable::matvec_i8` over the shapes the asm loops
//! branch on: column counts around the 4-column groups, the 16-column passes
//! and the 64-column blocks, 0 to 17 rows (odd counts, a single row), weights
//! at every byte offset (unaligned words), inputs shorter and longer than the
//! row, a spare accumulator, and fan-ins of several blocks. It prints the
//! count of cases and mismatches and exits with failure on any mismatch.
//! `firmware/ci.sh` runs it on QEMU's Cortex-M4.
#![no_std]
#![no_main]

use core::panic::PanicInfo;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use monitor_core::kernel::{self, portable};

/// Columns per row: every residue of the loops' 4-, 16- and 64-column steps.
const COLUMNS: [usize; 36] = [
    1, 2, 3, 4, 5, 7, 8, 13, 15, 16, 17, 18, 19, 20, 31, 32, 33, 47, 48, 63, 64, 65, 66, 79, 80,
    96, 127, 128, 129, 130, 143, 192, 200, 255, 256, 257,
];
const ROWS: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 17];
/// Fan-ins of several 64-column blocks, with their row counts.
const WIDE: [(usize, usize); 2] = [(1000, 5), (4099, 3)];
const MAX_ROWS: usize = 20;
const MAX_X: usize = 4099;

/// xorshift64: the same weights and inputs on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 16) as u32
    }

    fn fill_u8(&mut self, out: &mut [u8]) {
        out.iter_mut().for_each(|b| *b = self.next() as u8);
    }

    fn fill_i8(&mut self, out: &mut [i8]) {
        out.iter_mut().for_each(|b| *b = self.next() as i8);
    }

    fn fill_acc(&mut self, out: &mut [i32]) {
        out.iter_mut().for_each(|a| *a = self.next() as i32 >> 4);
    }
}

/// One shape, single and pair, against the portable kernel: `true` if equal.
fn check(weights: &[u8], n: usize, x: [&[i8]; 2], acc: [&[i32]; 2]) -> bool {
    let rows = acc[0].len();
    let mut expected = [[0i32; MAX_ROWS]; 2];
    let mut got = [[0i32; MAX_ROWS]; 2];
    for k in 0..2 {
        expected[k][..rows].copy_from_slice(acc[k]);
        got[k][..rows].copy_from_slice(acc[k]);
        portable::matvec_i8(weights, n, x[k], &mut expected[k][..rows]);
    }
    let mut single = got[0];
    kernel::matvec_i8(weights, n, x[0], &mut single[..rows]);
    let [g0, g1] = &mut got;
    kernel::matvec2_i8(weights, n, x, [&mut g0[..rows], &mut g1[..rows]]);
    single == expected[0] && got == expected
}

/// Random biases, multipliers and shifts of `rows` outputs on the 32-bit
/// path of `relu_requantize` (shifts 33..63), biases of `32 - bias_shift` bits.
struct Requant {
    bias: [u8; 4 * MAX_ROWS],
    mult: [u8; 4 * MAX_ROWS],
    shift: [u8; MAX_ROWS],
    rows: usize,
}

impl Requant {
    fn random(rng: &mut Rng, rows: usize, bias_shift: u32) -> Requant {
        let mut r = Requant {
            bias: [0; 4 * MAX_ROWS],
            mult: [0; 4 * MAX_ROWS],
            shift: [0; MAX_ROWS],
            rows,
        };
        for o in 0..rows {
            let b = (rng.next() as i32) >> bias_shift;
            let m = (1 << 30) | (rng.next() >> 2) as i32;
            r.bias[4 * o..4 * o + 4].copy_from_slice(&b.to_le_bytes());
            r.mult[4 * o..4 * o + 4].copy_from_slice(&m.to_le_bytes());
            r.shift[o] = 33 + (rng.next() % 30) as u8;
        }
        r
    }

    /// The layer of `weights`, `columns` wide, with these parameters.
    fn layer<'a>(&'a self, weights: &'a [u8], columns: usize) -> kernel::DenseRelu<'a> {
        kernel::DenseRelu {
            weights,
            columns,
            bias: &self.bias[..4 * self.rows],
            multiplier: &self.mult[..4 * self.rows],
            shift: &self.shift[..self.rows],
        }
    }
}

/// The fused hidden layer of two inputs (`kernel::dense2_relu_i8`, 64
/// columns, `rows` rows, at an unaligned offset in `w` when it is one), and
/// of one (`kernel::dense_relu_i8`) from six rows on,
/// against the portable kernel and `relu_requantize`, with random biases,
/// multipliers and shifts on the 32-bit path: `true` if equal.
fn check_fused(rng: &mut Rng, w: &[u8], rows: usize) -> bool {
    const N: usize = 64;
    let mut x = [[0i8; N]; 2];
    x.iter_mut().for_each(|x| rng.fill_i8(x));
    let requant = Requant::random(rng, rows, 12);
    let layer = requant.layer(&w[..rows * N], N);
    let mut got = [[0i8; MAX_ROWS]; 2];
    let [g0, g1] = &mut got;
    if !kernel::dense2_relu_i8(layer, [&x[0], &x[1]], [&mut g0[..rows], &mut g1[..rows]]) {
        return false;
    }
    // The one-input kernel from six rows on, against the pair's first.
    let mut single = [0i8; MAX_ROWS];
    if rows >= 6
        && (!kernel::dense_relu_i8(layer, &x[0], &mut single[..rows])
            || single[..rows] != got[0][..rows])
    {
        return false;
    }
    (0..2).all(|k| {
        let mut acc = [0i32; MAX_ROWS];
        for o in 0..rows {
            acc[o] =
                i32::from_le_bytes(requant.bias[4 * o..4 * o + 4].try_into().unwrap_or_default());
        }
        portable::matvec_i8(layer.weights, N, &x[k], &mut acc[..rows]);
        (0..rows).all(|o| {
            let m =
                i32::from_le_bytes(requant.mult[4 * o..4 * o + 4].try_into().unwrap_or_default());
            got[k][o] == monitor_core::requant::relu_requantize(acc[o], m, requant.shift[o])
        })
    })
}

/// Layer 0 of two evaluations (`kernel::first_pair_relu`, `outputs`
/// outputs, the multipliers at byte `offset`) against `pair_mac` and
/// `relu_requantize`, with random shared sums, goal weights, goals,
/// multipliers and shifts on the 32-bit path: `true` if equal.
fn check_first_pair(rng: &mut Rng, outputs: usize, offset: usize) -> bool {
    let mut channels = [[0u32; 2]; MAX_ROWS];
    let (mut mult, mut shift) = ([0u8; 4 * MAX_ROWS + 3], [0u8; MAX_ROWS]);
    for o in 0..outputs {
        channels[o] = [((rng.next() as i32) >> 8) as u32, rng.next()];
        let m = (1 << 30) | (rng.next() >> 2) as i32;
        mult[offset + 4 * o..offset + 4 * o + 4].copy_from_slice(&m.to_le_bytes());
        shift[o] = 33 + (rng.next() % 30) as u8;
    }
    let goals = [rng.next(), rng.next()];
    let mult = &mult[offset..offset + 4 * outputs];
    let mut got = [[0i8; MAX_ROWS]; 2];
    let [g0, g1] = &mut got;
    let out = [&mut g0[..outputs], &mut g1[..outputs]];
    if !kernel::first_pair_relu(&channels[..outputs], goals, (mult, &shift[..outputs]), out) {
        return false;
    }
    (0..2).all(|k| {
        (0..outputs).all(|o| {
            let [sum, w] = channels[o];
            let m = i32::from_le_bytes(mult[4 * o..4 * o + 4].try_into().unwrap_or_default());
            let acc = kernel::portable::pair_mac(sum as i32, w, goals[k]);
            got[k][o] == monitor_core::requant::relu_requantize(acc, m, shift[o])
        })
    })
}

/// The hazard scan's loop (`kernel::min_dist2_blocks`) over `blocks`
/// blocks of random points, some repeated and some at the query point,
/// against a sequential scan of `geometry::dist2`: `true` if the bits are
/// equal.
fn check_min_dist2(rng: &mut Rng, blocks: usize) -> bool {
    use monitor_core::Point;
    let coordinate = |rng: &mut Rng| (rng.next() as i32 >> 8) as f32 / 65_536.0;
    let p = Point::new(coordinate(rng), coordinate(rng));
    let mut points = [[Point::zeros(); kernel::DIST_BLOCK]; 17];
    for (i, h) in points.iter_mut().flatten().enumerate() {
        *h = match rng.next() % 8 {
            0 => p,
            1 if i > 0 => Point::new(coordinate(rng), p.y),
            _ => Point::new(coordinate(rng), coordinate(rng)),
        };
    }
    let points = &points[..blocks];
    let start = if blocks % 2 == 0 { f32::INFINITY } else { 0.25 };
    let expected = points.iter().flatten().fold(start, |m, h| {
        let d = monitor_core::geometry::dist2(h, &p);
        if d < m { d } else { m }
    });
    kernel::min_dist2_blocks(points, &p, start).to_bits() == expected.to_bits()
}

/// Layers 0 and 1 of two evaluations in one call
/// (`kernel::pair_layers_relu`, 64 outputs of layer 0, `rows` of layer 1)
/// against `first_pair_relu` and then `dense2_relu_i8`: `true` if equal.
fn check_layers(rng: &mut Rng, w: &[u8], rows: usize) -> bool {
    const N: usize = 64;
    let mut channels = [[0u32; 2]; N];
    let (mut mult0, mut shift0) = ([0u8; 4 * N], [0u8; N]);
    for (o, c) in channels.iter_mut().enumerate() {
        *c = [((rng.next() as i32) >> 8) as u32, rng.next()];
        let m = (1 << 30) | (rng.next() >> 2) as i32;
        mult0[4 * o..4 * o + 4].copy_from_slice(&m.to_le_bytes());
        shift0[o] = 33 + (rng.next() % 12) as u8;
    }
    let requant = Requant::random(rng, rows, 14);
    let goals = [rng.next(), rng.next()];
    let first =
        kernel::FirstRelu { channels: &channels, goals, multiplier: &mult0, shift: &shift0 };
    let next = requant.layer(&w[..rows * N], N);
    let mut got = [[0i8; MAX_ROWS]; 2];
    let [g0, g1] = &mut got;
    if !kernel::pair_layers_relu(first, next, [&mut g0[..rows], &mut g1[..rows]]) {
        return false;
    }
    let mut hidden = [[0i8; N]; 2];
    let [h0, h1] = &mut hidden;
    let mut expected = [[0i8; MAX_ROWS]; 2];
    let [e0, e1] = &mut expected;
    kernel::first_pair_relu(&channels, goals, (&mult0, &shift0), [h0, h1])
        && kernel::dense2_relu_i8(
            next,
            [&hidden[0], &hidden[1]],
            [&mut e0[..rows], &mut e1[..rows]],
        )
        && got == expected
}

#[entry]
fn main() -> ! {
    assert!(kernel::BACKEND == kernel::Backend::ArmDsp, "built without the arm-dsp kernel");
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut w = [0u8; 16 * 1024];
    rng.fill_u8(&mut w);
    let mut xs = [[0i8; MAX_X]; 2];
    let (mut cases, mut bad) = (0u32, 0u32);
    let mut acc = [[0i32; MAX_ROWS]; 2];
    for &n in &COLUMNS {
        for &m in &ROWS {
            for offset in 0..4 {
                for (shorter, longer) in [(0, 0), (1, 0), (5, 0), (17, 0), (0, 3)] {
                    let len = (n + longer).saturating_sub(shorter);
                    xs.iter_mut().for_each(|x| rng.fill_i8(&mut x[..len]));
                    let weights = &w[offset..offset + n * m + rng.next() as usize % 3];
                    for spare in [0, 1] {
                        let rows = (m + spare).min(MAX_ROWS);
                        acc.iter_mut().for_each(|a| rng.fill_acc(&mut a[..rows]));
                        cases += 1;
                        let x = [&xs[0][..len], &xs[1][..len]];
                        if !check(weights, n, x, [&acc[0][..rows], &acc[1][..rows]]) {
                            bad += 1;
                            hprintln!(
                                "mismatch n={} m={} offset={} x={} acc={}",
                                n,
                                m,
                                offset,
                                len,
                                rows
                            );
                        }
                    }
                }
            }
        }
    }
    for &(n, m) in &WIDE {
        xs.iter_mut().for_each(|x| rng.fill_i8(&mut x[..n]));
        acc.iter_mut().for_each(|a| rng.fill_acc(&mut a[..m]));
        cases += 1;
        let x = [&xs[0][..n], &xs[1][..n]];
        if !check(&w[1..1 + n * m], n, x, [&acc[0][..m], &acc[1][..m]]) {
            bad += 1;
            hprintln!("mismatch n={} m={}", n, m);
        }
    }
    for rows in 3..=MAX_ROWS {
        for offset in 0..4 {
            cases += 1;
            if !check_fused(&mut rng, &w[offset..], rows) {
                bad += 1;
                hprintln!("fused mismatch rows={} offset={}", rows, offset);
            }
        }
    }
    for outputs in 1..=MAX_ROWS {
        for offset in 0..4 {
            cases += 1;
            if !check_first_pair(&mut rng, outputs, offset) {
                bad += 1;
                hprintln!("layer-0 pair mismatch outputs={} offset={}", outputs, offset);
            }
        }
    }
    for len in 0..=40 {
        for offset in 0..4 {
            cases += 1;
            rng.fill_i8(&mut xs[0][..len + 3]);
            let (w, x) =
                (&w[offset..offset + len], &xs[0][3 - offset..3 - offset + len + offset % 2]);
            if kernel::dot_i8(w, x) != portable::dot_i8(w, x) {
                bad += 1;
                hprintln!("dot mismatch len={} offset={}", len, offset);
            }
        }
    }
    for rows in 3..=MAX_ROWS {
        cases += 1;
        if !check_layers(&mut rng, &w[rows % 4..], rows) {
            bad += 1;
            hprintln!("layers 0 and 1 mismatch rows={}", rows);
        }
    }
    for blocks in 0..=17 {
        cases += 1;
        if !check_min_dist2(&mut rng, blocks) {
            bad += 1;
            hprintln!("hazard scan mismatch blocks={}", blocks);
        }
    }
    hprintln!("kernel check: {} cases, {} mismatches", cases, bad);
    debug::exit(if bad == 0 { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    loop {}
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
