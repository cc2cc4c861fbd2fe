//! The MLP: layers, initialisation, inference, and the training pass with its
//! tape.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::grads::Grads;
use super::matrix::{Matrix, Operand, matmul};

/// Elementwise nonlinearity after an affine layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `y = z`.
    Identity,
    /// `y = max(z, 0)`; its derivative at `z = 0` is taken as 0, as PyTorch does.
    Relu,
    /// `y = tanh(z)`.
    Tanh,
}

impl Activation {
    fn apply(self, values: &mut [f32]) {
        match self {
            Self::Identity => {}
            Self::Relu => values.iter_mut().for_each(|v| *v = v.max(0.0)),
            Self::Tanh => values.iter_mut().for_each(|v| *v = v.tanh()),
        }
    }

    /// `delta ⊙ f'(z)`, with `f'` written through the output `y = f(z)` so
    /// that the tape needs to keep only the outputs.
    fn backprop(self, delta: &mut [f32], output: &[f32]) {
        match self {
            Self::Identity => {}
            // A select, not a conditional store, so that the loop vectorises
            // (a branch on the sign costs a misprediction per element).
            Self::Relu => {
                delta.iter_mut().zip(output).for_each(|(d, &y)| *d = if y > 0.0 { *d } else { 0.0 })
            }
            Self::Tanh => delta.iter_mut().zip(output).for_each(|(d, &y)| *d *= 1.0 - y * y),
        }
    }
}

/// One affine layer `y = W x + b`, `W` is `outputs × inputs` row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// `outputs · inputs` weights, one output row after another.
    pub weight: Vec<f32>,
    /// `outputs` biases.
    pub bias: Vec<f32>,
}

impl Dense {
    /// A zero layer.
    pub fn zeros(inputs: usize, outputs: usize) -> Self {
        Self { inputs, outputs, weight: vec![0.0; inputs * outputs], bias: vec![0.0; outputs] }
    }

    /// Sets the weights of the input columns `cols` to zero, so that those inputs no longer
    /// reach the outputs.
    ///
    /// # Panics
    /// If a column is not below `inputs`.
    pub fn zero_inputs(&mut self, cols: &[usize]) {
        for row in self.weight.chunks_exact_mut(self.inputs) {
            cols.iter().for_each(|&c| row[c] = 0.0);
        }
    }

    fn weight_view(&self) -> Operand<'_> {
        Operand::new(&self.weight, self.outputs, self.inputs)
    }

    /// `y = x · Wᵀ + b` into `y`, reusing its allocation.
    fn affine(&self, x: &Matrix, y: &mut Matrix) {
        assert_eq!(x.cols, self.inputs, "layer of {} inputs fed {} columns", self.inputs, x.cols);
        y.set_shape(x.rows, self.outputs);
        matmul(&mut y.data, x.view(), self.weight_view().t(), false);
        for row in y.data.chunks_exact_mut(self.outputs) {
            row.iter_mut().zip(&self.bias).for_each(|(v, b)| *v += b);
        }
    }

    /// The layer's shape problem, if any.
    fn check(&self, layer: usize) -> Result<(), ShapeError> {
        let expected = self.inputs * self.outputs;
        if self.weight.len() != expected {
            return Err(ShapeError::Weight { layer, expected, got: self.weight.len() });
        }
        if self.bias.len() != self.outputs {
            return Err(ShapeError::Bias { layer, expected: self.outputs, got: self.bias.len() });
        }
        Ok(())
    }
}

/// Why an [`Mlp`] (typically one read from a file) is inconsistent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ShapeError {
    /// The network has no layer.
    #[error("the network has no layer")]
    NoLayer,
    /// A layer's weight array has the wrong length.
    #[error("layer {layer}: expected {expected} weights, got {got}")]
    Weight {
        /// Index of the layer.
        layer: usize,
        /// `inputs · outputs`.
        expected: usize,
        /// Length found.
        got: usize,
    },
    /// A layer's bias array has the wrong length.
    #[error("layer {layer}: expected {expected} biases, got {got}")]
    Bias {
        /// Index of the layer.
        layer: usize,
        /// `outputs`.
        expected: usize,
        /// Length found.
        got: usize,
    },
    /// A layer's input width differs from the previous layer's output width.
    #[error("layer {layer}: expected {expected} inputs (previous layer's outputs), got {got}")]
    Chain {
        /// Index of the layer.
        layer: usize,
        /// Outputs of layer `layer - 1`.
        expected: usize,
        /// Inputs declared by layer `layer`.
        got: usize,
    },
}

/// Affine layers with `hidden` after every layer but the last and `output`
/// after the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    /// The layers, input side first.
    pub layers: Vec<Dense>,
    /// Activation after every layer but the last.
    pub hidden: Activation,
    /// Activation after the last layer.
    pub output: Activation,
}

/// Cached activations of one training forward pass; reusable across calls (no
/// realloc when shapes repeat).
#[derive(Debug, Default, Clone)]
pub struct Tape {
    /// `acts[0]` is the input, `acts[l + 1]` the activated output of layer `l`.
    acts: Vec<Matrix>,
}

impl Mlp {
    /// sizes = [in, h1, ..., out]; PyTorch's default init (uniform
    /// ±1/sqrt(fan_in) for W and b), drawn layer by layer, weights before
    /// biases, in storage order.
    ///
    /// # Panics
    /// If `sizes` has fewer than two entries or contains a zero.
    pub fn new(
        sizes: &[usize],
        hidden: Activation,
        output: Activation,
        rng: &mut impl Rng,
    ) -> Self {
        assert!(sizes.len() >= 2, "an MLP needs input and output sizes, got {sizes:?}");
        assert!(sizes.iter().all(|&s| s > 0), "MLP sizes must be positive, got {sizes:?}");
        let layers = sizes
            .windows(2)
            .map(|w| {
                let bound = 1.0 / (w[0] as f32).sqrt();
                let mut draw = || rng.random_range(-bound..bound);
                let weight = (0..w[0] * w[1]).map(|_| draw()).collect();
                let bias = (0..w[1]).map(|_| draw()).collect();
                Dense { inputs: w[0], outputs: w[1], weight, bias }
            })
            .collect();
        Self { layers, hidden, output }
    }

    /// Checks that every array has its declared length and that the layers
    /// chain; run it on a network read from a file before using it.
    ///
    /// # Errors
    /// The first [`ShapeError`] found, from the input side.
    pub fn validate(&self) -> Result<(), ShapeError> {
        if self.layers.is_empty() {
            return Err(ShapeError::NoLayer);
        }
        for (layer, dense) in self.layers.iter().enumerate() {
            dense.check(layer)?;
            if layer > 0 && self.layers[layer - 1].outputs != dense.inputs {
                let expected = self.layers[layer - 1].outputs;
                return Err(ShapeError::Chain { layer, expected, got: dense.inputs });
            }
        }
        Ok(())
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs)
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    fn activation(&self, layer: usize) -> Activation {
        if layer + 1 == self.layers.len() { self.output } else { self.hidden }
    }

    /// Inference on a batch (no tape). Allocates its output and one scratch
    /// matrix.
    ///
    /// # Panics
    /// If `x.cols != self.inputs()`.
    pub fn forward(&self, x: &Matrix) -> Matrix {
        let mut cur = x.clone();
        let mut next = Matrix::zeros(0, 0);
        for (l, layer) in self.layers.iter().enumerate() {
            layer.affine(&cur, &mut next);
            self.activation(l).apply(&mut next.data);
            std::mem::swap(&mut cur, &mut next);
        }
        cur
    }

    /// Training forward: records what backward needs in `tape` and returns the
    /// output.
    ///
    /// # Panics
    /// If `x.cols != self.inputs()`.
    pub fn forward_train<'t>(&self, x: &Matrix, tape: &'t mut Tape) -> &'t Matrix {
        let acts = &mut tape.acts;
        acts.resize_with(self.layers.len() + 1, || Matrix::zeros(0, 0));
        acts[0].set_shape(x.rows, x.cols);
        acts[0].data.copy_from_slice(&x.data);
        for (l, layer) in self.layers.iter().enumerate() {
            let (done, rest) = acts.split_at_mut(l + 1);
            layer.affine(&done[l], &mut rest[0]);
            self.activation(l).apply(&mut rest[0].data);
        }
        &acts[self.layers.len()]
    }

    /// Backward of the last `forward_train` recorded in `tape`: ADDS
    /// dLoss/dparams into `grads` (so two passes can be summed), and writes
    /// dLoss/dx into `grad_input` when given (reshaped to `batch × inputs`).
    /// It uses the weights as they are now, so call it before the optimiser
    /// steps this network.
    ///
    /// # Panics
    /// If `tape` was not recorded by this network's `forward_train`, if
    /// `grad_output` is not `batch × outputs`, or if `grads` is not shaped like
    /// this network.
    pub fn backward(
        &self,
        tape: &Tape,
        grad_output: &Matrix,
        grads: &mut Grads,
        grad_input: Option<&mut Matrix>,
    ) {
        let n = self.layers.len();
        assert_eq!(tape.acts.len(), n + 1, "tape recorded by a network of another depth");
        let out = &tape.acts[n];
        assert_eq!(
            (grad_output.rows, grad_output.cols),
            (out.rows, out.cols),
            "grad_output shape differs from the recorded output"
        );
        grads.check_like(self);
        let (layer_grads, delta, delta_prev) = grads.parts_mut();
        delta.set_shape(out.rows, out.cols);
        delta.data.copy_from_slice(&grad_output.data);
        self.output.backprop(&mut delta.data, &out.data);
        let mut grad_input = grad_input;
        for l in (0..n).rev() {
            let (layer, input) = (&self.layers[l], &tape.acts[l]);
            assert_eq!(input.cols, layer.inputs, "tape recorded by a network of another shape");
            accumulate_param_grads(&mut layer_grads[l], delta, input);
            let target = match (l, grad_input.as_deref_mut()) {
                (0, None) => break,
                (0, Some(gx)) => gx,
                _ => &mut *delta_prev,
            };
            target.set_shape(delta.rows, layer.inputs);
            matmul(&mut target.data, delta.view(), layer.weight_view(), false);
            if l > 0 {
                self.hidden.backprop(&mut delta_prev.data, &input.data);
                std::mem::swap(delta, delta_prev);
            }
        }
    }

    /// target ← (1−tau)·target + tau·source, parameter-wise (Polyak averaging).
    ///
    /// # Panics
    /// If `source` is shaped differently.
    pub fn polyak_from(&mut self, source: &Mlp, tau: f32) {
        assert_eq!(self.layers.len(), source.layers.len(), "polyak between different depths");
        for (t, s) in self.layers.iter_mut().zip(&source.layers) {
            assert_eq!((t.inputs, t.outputs), (s.inputs, s.outputs), "polyak between shapes");
            let pairs = t.weight.iter_mut().zip(&s.weight).chain(t.bias.iter_mut().zip(&s.bias));
            pairs.for_each(|(t, &s)| *t = (1.0 - tau) * *t + tau * s);
        }
    }

    /// Weights and biases, all layers.
    pub fn parameter_count(&self) -> usize {
        self.layers.iter().map(|l| l.weight.len() + l.bias.len()).sum()
    }
}

/// `dW += deltaᵀ · input`, `db += Σ_rows delta`.
fn accumulate_param_grads(grad: &mut Dense, delta: &Matrix, input: &Matrix) {
    matmul(&mut grad.weight, delta.view().t(), input.view(), true);
    for row in delta.data.chunks_exact(delta.cols.max(1)) {
        grad.bias.iter_mut().zip(row).for_each(|(b, d)| *b += d);
    }
}
