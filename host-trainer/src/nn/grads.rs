//! Parameter gradients, plus the backward pass's reusable scratch.

use super::matrix::Matrix;
use super::mlp::{Dense, Mlp};

/// Gradients shaped like an Mlp's parameters.
///
/// Equality compares the gradients only, not the scratch buffers that
/// [`Mlp::backward`] keeps here to avoid allocating.
#[derive(Debug, Clone)]
pub struct Grads {
    layers: Vec<Dense>,
    delta: Matrix,
    delta_prev: Matrix,
}

impl PartialEq for Grads {
    fn eq(&self, other: &Self) -> bool {
        self.layers == other.layers
    }
}

impl Grads {
    /// Zero gradients for `mlp`'s parameters.
    pub fn zeros_like(mlp: &Mlp) -> Self {
        Self {
            layers: mlp.layers.iter().map(|l| Dense::zeros(l.inputs, l.outputs)).collect(),
            delta: Matrix::zeros(0, 0),
            delta_prev: Matrix::zeros(0, 0),
        }
    }

    /// The gradient of each layer's weights and biases, input side first.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// Zeroes the first layer's gradient of the input columns `cols` ([`Dense::zero_inputs`]).
    pub fn zero_inputs(&mut self, cols: &[usize]) {
        if let Some(first) = self.layers.first_mut() {
            first.zero_inputs(cols);
        }
    }

    /// Adds `other`'s gradients to these.
    ///
    /// # Panics
    /// If `other` is shaped for another network.
    pub fn add(&mut self, other: &Grads) {
        assert_eq!(self.layers.len(), other.layers.len(), "gradients of another network");
        for (a, b) in self.layers.iter_mut().zip(&other.layers) {
            assert_eq!((a.inputs, a.outputs), (b.inputs, b.outputs), "gradients of another layer");
            a.weight.iter_mut().zip(&b.weight).for_each(|(x, y)| *x += y);
            a.bias.iter_mut().zip(&b.bias).for_each(|(x, y)| *x += y);
        }
    }

    /// Sets every gradient to zero (before accumulating a new batch).
    pub fn zero(&mut self) {
        self.arrays_mut().for_each(|a| a.fill(0.0));
    }

    /// Multiplies every gradient by `k`.
    pub fn scale(&mut self, k: f32) {
        self.arrays_mut().for_each(|a| a.iter_mut().for_each(|g| *g *= k));
    }

    /// The Euclidean norm of all gradients together, summed in `f64`.
    pub fn global_norm(&self) -> f32 {
        let arrays = self.layers.iter().flat_map(|l| [l.weight.as_slice(), l.bias.as_slice()]);
        let squares = |a: &[f32]| a.iter().map(|&g| f64::from(g) * f64::from(g)).sum::<f64>();
        arrays.map(squares).sum::<f64>().sqrt() as f32
    }

    /// Every gradient array, for loops that should vectorise.
    fn arrays_mut(&mut self) -> impl Iterator<Item = &mut [f32]> {
        self.layers.iter_mut().flat_map(|l| [l.weight.as_mut_slice(), l.bias.as_mut_slice()])
    }

    /// # Panics
    /// If these gradients are not shaped like `mlp`.
    pub(crate) fn check_like(&self, mlp: &Mlp) {
        let same = self.layers.len() == mlp.layers.len()
            && self.layers.iter().zip(&mlp.layers).all(|(g, l)| {
                (g.inputs, g.outputs, g.weight.len(), g.bias.len())
                    == (l.inputs, l.outputs, l.weight.len(), l.bias.len())
            });
        assert!(same, "gradients are not shaped like the network (use Grads::zeros_like)");
    }

    /// The gradients and the two backward scratch buffers, borrowed apart.
    pub(crate) fn parts_mut(&mut self) -> (&mut [Dense], &mut Matrix, &mut Matrix) {
        (&mut self.layers, &mut self.delta, &mut self.delta_prev)
    }
}
