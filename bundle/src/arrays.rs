//! Little-endian byte arrays of one model, and views of them.

use monitor_core::requant::fixed_point_multiplier;
use monitor_core::{
    Geometry, LayerOutput, LeSlice, LyapunovForm, Model, ModelError, ObservationScaling, QLayer,
    QMlp, RadiusTable,
};

/// A requantization multiplier that the fixed-point format cannot hold.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("layer {layer}, channel {channel}: multiplier {multiplier} is not representable")]
pub struct QuantizeError {
    /// Index of the layer.
    pub layer: usize,
    /// Output channel.
    pub channel: usize,
    /// The real multiplier `s_in · s_w / s_out`.
    pub multiplier: f64,
}

/// One quantized layer's arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerArrays {
    /// Input width.
    pub inputs: u16,
    /// Output width.
    pub outputs: u16,
    /// Row-major int8 weights, as bytes.
    pub weights: Vec<u8>,
    /// `i32` biases, little-endian.
    pub bias: Vec<u8>,
    /// `f32` weight scales, little-endian, per channel or one.
    pub weight_scale: Vec<u8>,
    /// Real value of one input step.
    pub input_scale: f32,
    /// For a hidden layer: output scale, `i32` multipliers and `u8` shifts.
    pub requant: Option<(f32, Vec<u8>, Vec<u8>)>,
}

impl LayerArrays {
    /// A layer from int8 weights, accumulator-unit biases and real scales; a
    /// hidden layer (`output_scale` given) gets its fixed-point multipliers
    /// `s_in · s_w[o] / s_out`.
    ///
    /// # Errors
    /// [`QuantizeError`] for a multiplier outside the fixed-point range
    /// (`layer` is 0; the caller renumbers).
    pub fn new(
        shape: (usize, usize),
        weights: &[i8],
        bias: &[i32],
        weight_scale: &[f32],
        input_scale: f32,
        output_scale: Option<f32>,
    ) -> Result<Self, QuantizeError> {
        let requant = match output_scale {
            None => None,
            Some(s_out) => Some(requant_arrays(weight_scale, input_scale, s_out)?),
        };
        Ok(Self {
            inputs: u16::try_from(shape.0).unwrap_or(u16::MAX),
            outputs: u16::try_from(shape.1).unwrap_or(u16::MAX),
            weights: weights.iter().map(|&w| w as u8).collect(),
            bias: le_bytes(bias.iter().map(|b| b.to_le_bytes())),
            weight_scale: le_bytes(weight_scale.iter().map(|s| s.to_le_bytes())),
            input_scale,
            requant,
        })
    }

    /// The borrowed view monitor-core evaluates.
    pub fn view(&self) -> QLayer<'_> {
        let output = match &self.requant {
            Some((output_scale, m, s)) => LayerOutput::Requantize {
                output_scale: *output_scale,
                multiplier: LeSlice::new(m),
                shift: LeSlice::new(s),
            },
            None => LayerOutput::Linear,
        };
        QLayer {
            inputs: self.inputs,
            outputs: self.outputs,
            weights: LeSlice::new(&self.weights),
            bias: LeSlice::new(&self.bias),
            weight_scale: LeSlice::new(&self.weight_scale),
            input_scale: self.input_scale,
            output,
        }
    }
}

fn requant_arrays(
    weight_scale: &[f32],
    input_scale: f32,
    output_scale: f32,
) -> Result<(f32, Vec<u8>, Vec<u8>), QuantizeError> {
    let mut multipliers = Vec::with_capacity(weight_scale.len());
    let mut shifts = Vec::with_capacity(weight_scale.len());
    for (channel, &s_w) in weight_scale.iter().enumerate() {
        let multiplier = f64::from(input_scale) * f64::from(s_w) / f64::from(output_scale);
        let (m, s) = fixed_point_multiplier(multiplier).ok_or(QuantizeError {
            layer: 0,
            channel,
            multiplier,
        })?;
        multipliers.extend(m.to_le_bytes());
        shifts.push(s);
    }
    Ok((output_scale, multipliers, shifts))
}

fn le_bytes<const N: usize>(items: impl Iterator<Item = [u8; N]>) -> Vec<u8> {
    items.flatten().collect()
}

/// A network's layers, input first.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NetArrays(pub Vec<LayerArrays>);

impl NetArrays {
    /// The borrowed view; layers beyond monitor-core's capacity are dropped
    /// (and then fail validation by shape).
    pub fn view(&self) -> QMlp<'_> {
        let mut layers = heapless::Vec::new();
        for layer in &self.0 {
            if layers.push(layer.view()).is_err() {
                break;
            }
        }
        QMlp { layers }
    }
}

/// Every array of one model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelArrays {
    /// The Lyapunov network.
    pub lyapunov: NetArrays,
    /// The policy network.
    pub policy: NetArrays,
    /// `f32` reciprocal observation steps, little-endian.
    pub inv_step: Vec<u8>,
    /// `f32` table keys, little-endian.
    pub keys: Vec<u8>,
    /// `f32` table radii, little-endian.
    pub radii: Vec<u8>,
    /// The robot's geometry.
    pub geometry: Geometry,
    /// The bound on the quantization error of V.
    pub v_error_bound: f32,
    /// How V is formed from its network's output.
    pub lyapunov_form: LyapunovForm,
}

impl ModelArrays {
    /// Sets the observation scaling from reciprocal steps.
    pub fn set_inv_step(&mut self, inv_step: &[f32]) {
        self.inv_step = le_bytes(inv_step.iter().map(|v| v.to_le_bytes()));
    }

    /// Sets the radius table.
    pub fn set_table(&mut self, keys: &[f32], radii: &[f32]) {
        self.keys = le_bytes(keys.iter().map(|v| v.to_le_bytes()));
        self.radii = le_bytes(radii.iter().map(|v| v.to_le_bytes()));
    }

    /// The borrowed model monitor-core runs.
    pub fn view(&self) -> Model<'_> {
        Model::new(
            self.lyapunov.view(),
            self.policy.view(),
            ObservationScaling::new(LeSlice::new(&self.inv_step)),
            RadiusTable::new(LeSlice::new(&self.keys), LeSlice::new(&self.radii)),
            self.geometry,
            self.v_error_bound,
        )
        .with_lyapunov_form(self.lyapunov_form)
    }

    /// Validates the view.
    ///
    /// # Errors
    /// The [`ModelError`] of [`Model::validate`].
    pub fn validate(&self) -> Result<(), ModelError> {
        self.view().validate()
    }
}

impl LayerArrays {
    /// Owned copies of a view's arrays.
    pub fn from_view(layer: &QLayer<'_>) -> Self {
        let requant = match layer.output {
            LayerOutput::Requantize { output_scale, multiplier, shift } => {
                Some((output_scale, multiplier.bytes().to_vec(), shift.bytes().to_vec()))
            }
            LayerOutput::Linear => None,
        };
        Self {
            inputs: layer.inputs,
            outputs: layer.outputs,
            weights: layer.weights.bytes().to_vec(),
            bias: layer.bias.bytes().to_vec(),
            weight_scale: layer.weight_scale.bytes().to_vec(),
            input_scale: layer.input_scale,
            requant,
        }
    }
}

impl NetArrays {
    /// Owned copies of a view's layers.
    pub fn from_view(net: &QMlp<'_>) -> Self {
        Self(net.layers.iter().map(LayerArrays::from_view).collect())
    }
}

impl ModelArrays {
    /// Owned copies of every array of `model`: `from_view(&m).view() == m`.
    pub fn from_view(model: &Model<'_>) -> Self {
        Self {
            lyapunov: NetArrays::from_view(&model.lyapunov),
            policy: NetArrays::from_view(&model.policy),
            inv_step: model.scaling.inv_step.bytes().to_vec(),
            keys: model.table.keys.bytes().to_vec(),
            radii: model.table.radii.bytes().to_vec(),
            geometry: model.geometry,
            v_error_bound: model.v_error_bound,
            lyapunov_form: model.lyapunov_form,
        }
    }
}
