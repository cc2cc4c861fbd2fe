//! The named arrays of a bundle, in the order both emitters write them.

use monitor_core::{Bundle, LayerOutput, QLayer, QMlp};

/// One byte array of the model.
#[derive(Debug, Clone)]
pub struct Array<'a> {
    /// Item name, prefix included.
    pub name: String,
    /// What the bytes are, for the doc comment.
    pub doc: String,
    /// The little-endian bytes, exactly as the bundle holds them.
    pub bytes: &'a [u8],
}

/// The names of one layer's arrays.
#[derive(Debug, Clone)]
pub struct LayerNames {
    /// Row-major int8 weights.
    pub weights: String,
    /// `i32` biases.
    pub bias: String,
    /// `f32` weight scales.
    pub weight_scale: String,
    /// `i32` requantization mantissas.
    pub multiplier: String,
    /// Requantization shifts.
    pub shift: String,
}

impl LayerNames {
    /// Names for layer `index` of the network tagged `tag` (`V` or `PI`).
    pub fn new(prefix: &str, tag: &str, index: usize) -> Self {
        let name = |what: &str| format!("{prefix}{tag}_L{index}_{what}");
        Self {
            weights: name("WEIGHTS"),
            bias: name("BIAS"),
            weight_scale: name("WEIGHT_SCALE"),
            multiplier: name("MULTIPLIER"),
            shift: name("SHIFT"),
        }
    }
}

/// The two networks: tag for names, label for docs.
pub fn networks<'b, 'a>(bundle: &'b Bundle<'a>) -> [(&'static str, &'static str, &'b QMlp<'a>); 2] {
    [("V", "V", &bundle.model.lyapunov), ("PI", "policy", &bundle.model.policy)]
}

/// Every array of `bundle`: per layer weights, biases, weight scales (and
/// multipliers and shifts for hidden layers), then the observation steps and
/// the radius table.
pub fn arrays<'a>(bundle: &Bundle<'a>, prefix: &str) -> Vec<Array<'a>> {
    let mut out = Vec::new();
    for (tag, label, net) in networks(bundle) {
        for (index, layer) in net.layers.iter().enumerate() {
            layer_arrays(&mut out, &LayerNames::new(prefix, tag, index), label, index, layer);
        }
    }
    let model = &bundle.model;
    let inv_step = model.scaling.inv_step.bytes();
    let (keys, radii) = (model.table.keys.bytes(), model.table.radii.bytes());
    let mut push = |name: &str, doc: String, bytes| {
        out.push(Array { name: format!("{prefix}{name}"), doc, bytes });
    };
    push("INV_STEP", format!("Reciprocal observation steps, {}.", f32s(inv_step)), inv_step);
    push("KEYS", format!("Radius-table keys (levels of V), {}.", f32s(keys)), keys);
    push("RADII", format!("Radius-table radii in metres, {}.", f32s(radii)), radii);
    out
}

fn layer_arrays<'a>(
    out: &mut Vec<Array<'a>>,
    names: &LayerNames,
    label: &str,
    index: usize,
    layer: &QLayer<'a>,
) {
    let mut push = |name: &String, what: String, bytes: &'a [u8]| {
        let doc = format!("{label} layer {index}: {what}.");
        out.push(Array { name: name.clone(), doc, bytes });
    };
    let (o, i) = (layer.outputs, layer.inputs);
    push(&names.weights, format!("row-major {o}×{i} int8 weights"), layer.weights.bytes());
    let bias = layer.bias.bytes();
    push(
        &names.bias,
        format!("{} in accumulator units", count(bias.len() / 4, "`i32` bias")),
        bias,
    );
    let scale = layer.weight_scale.bytes();
    push(&names.weight_scale, format!("weight scales, {}", f32s(scale)), scale);
    if let LayerOutput::Requantize { multiplier, shift, .. } = layer.output {
        let what = count(multiplier.len(), "`i32` requantization mantissa");
        push(&names.multiplier, what, multiplier.bytes());
        push(&names.shift, count(shift.len(), "requantization right shift"), shift.bytes());
    }
}

/// "n `f32` values: a, b" for up to four values, else "n `f32` values: a … z".
fn f32s(bytes: &[u8]) -> String {
    let values: Vec<f32> =
        bytes.as_chunks::<4>().0.iter().map(|c| f32::from_le_bytes(*c)).collect();
    let shown = match values.as_slice() {
        [first, .., last] if values.len() > 4 => format!("{first:?} … {last:?}"),
        v => v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "),
    };
    format!("{}: {shown}", count(values.len(), "`f32` value"))
}

/// "1 thing", "2 things"; "bias" takes "es".
fn count(n: usize, noun: &str) -> String {
    let plural = if n == 1 {
        ""
    } else if noun.ends_with('s') {
        "es"
    } else {
        "s"
    };
    format!("{n} {noun}{plural}")
}
