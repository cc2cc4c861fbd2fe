//! The training hot path (forward_train, backward, mse_grad, Adam step)
//! allocates nothing of its own once a batch size has been seen.
//!
//! `gemm` 0.18 allocates inside every product that takes its general path
//! (`gemm_basic_generic`: a flag vector for packed blocks, and a packing
//! buffer when it packs), and offers no entry point that takes a caller's
//! buffer. So the test allows at most those two per product, and requires
//! the count to be the same in every update: buffers of ours that grew or
//! were rebuilt would show up as extra or changing allocations.
//!
//! A counting global allocator needs `unsafe impl GlobalAlloc`; it only
//! forwards to the system allocator. The count is per thread, so other test
//! threads do not disturb it.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use host_trainer::nn::{Activation, Adam, Grads, Matrix, Mlp, Tape, mse_grad};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call is forwarded unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the counter is a const-initialised thread local
// that needs no allocation of its own.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_update_loop_does_not_allocate_after_warm_up() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut net = Mlp::new(&[14, 64, 64, 1], Activation::Relu, Activation::Identity, &mut rng);
    let mut adam = Adam::new(&net, 1e-3).with_clip(1.0);
    let x =
        Matrix::from_rows(256, 14, (0..256 * 14).map(|_| rng.random_range(-1.0..1.0)).collect());
    let y = Matrix::from_rows(256, 1, (0..256).map(|_| rng.random_range(-1.0..1.0)).collect());
    let (mut tape, mut grads) = (Tape::default(), Grads::zeros_like(&net));
    let (mut dy, mut dx) = (Matrix::zeros(0, 0), Matrix::zeros(0, 0));
    let mut update = |net: &mut Mlp| {
        grads.zero();
        mse_grad(net.forward_train(&x, &mut tape), &y, &mut dy);
        net.backward(&tape, &dy, &mut grads, Some(&mut dx));
        adam.step(net, &grads);
    };
    update(&mut net);
    let per_update: Vec<usize> = (0..5)
        .map(|_| {
            let before = allocations();
            update(&mut net);
            allocations() - before
        })
        .collect();
    // Three layers: a forward product, a weight-gradient product and an
    // input-gradient product each.
    let gemm_budget = 2 * 3 * net.layers.len();
    assert!(per_update.windows(2).all(|w| w[0] == w[1]), "allocations vary: {per_update:?}");
    assert!(
        per_update[0] <= gemm_budget,
        "{} allocations per update, budget {gemm_budget}",
        per_update[0]
    );
}
