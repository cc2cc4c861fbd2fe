//! Quantization into monitor-core's int8 format, evaluated by monitor-core.

use host_trainer::export::error::CertifyError;
use host_trainer::nn::{Activation, Dense, Matrix, Mlp};
use host_trainer::quantize::eval::{QuantEval, measure};
use host_trainer::quantize::state_box::StateBox;
use host_trainer::quantize::{QuantizeConfig, quantize_net};
use host_trainer::v_function::VFunction;
use model_bundle::ModelArrays;
use monitor_core::{Geometry, LyapunovForm};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn geometry() -> Geometry {
    Geometry {
        robot_radius: 0.3,
        hazard_radius: 0.2,
        safety_margin: 0.0,
        goal_tolerance: 0.3,
        workspace_bound: 8.0,
    }
}

fn arrays(v: &Mlp, pi: &Mlp, bx: &StateBox, calib: &Matrix) -> ModelArrays {
    let inv_step = bx.inv_step();
    let config = QuantizeConfig::default();
    let mut arrays = ModelArrays {
        lyapunov: quantize_net("lyapunov", v, &inv_step, calib, config).expect("V quantizes"),
        policy: quantize_net("policy", pi, &inv_step, calib, config).expect("policy quantizes"),
        inv_step: Vec::new(),
        keys: Vec::new(),
        radii: Vec::new(),
        geometry: geometry(),
        v_error_bound: 0.0,
        lyapunov_form: Default::default(),
    };
    arrays.set_inv_step(&inv_step);
    arrays
}

fn point_box() -> StateBox {
    let mut lo = vec![-1.0f32, -1.0];
    let mut hi = vec![1.0f32, 1.0];
    for i in 0..12 {
        // The accelerometer z (index 4) sits near 9.81, as on the robot.
        let (l, h) =
            if i == 2 { (8.0, 11.5) } else { (-2.0 - i as f32 * 0.3, 1.5 + i as f32 * 0.2) };
        lo.push(l);
        hi.push(h);
    }
    StateBox::new(lo, hi).expect("valid box")
}

/// Random V and policy of the point's shapes.
fn point_nets(rng: &mut ChaCha8Rng) -> (Mlp, Mlp) {
    let v = Mlp::new(&[14, 64, 64, 1], Activation::Relu, Activation::Identity, rng);
    let pi = Mlp::new(&[14, 64, 64, 2], Activation::Relu, Activation::Tanh, rng);
    (v, pi)
}

#[test]
fn point_shaped_nets_match_the_float_nets() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (v, pi) = point_nets(&mut rng);
    let bx = point_box();
    let calib = bx.sample_matrix(&mut rng, 20_000);
    let arrays = arrays(&v, &pi, &bx, &calib);
    let q = QuantEval::new(&arrays).expect("valid nets");
    let test = bx.sample_matrix(&mut rng, 50_000);
    let err = measure(&q, &VFunction::network(v.clone()), &pi, &test).expect("in box");
    let v_f = v.forward(&test);
    let spread = v_f.data.iter().fold(f32::NEG_INFINITY, |m, &x| m.max(x))
        - v_f.data.iter().fold(f32::INFINITY, |m, &x| m.min(x));
    // int8 with per-channel scales: the worst V error is a few percent of V's range.
    assert!(err.v_max < 0.05 * spread, "V error {err:?} against range {spread}");
    assert!(err.v_mean < 0.01 * spread, "mean V error {err:?} against range {spread}");
    assert!(err.action_max < 0.1, "action error {err:?}");
    // The cone form adds no error: | |n_q| − |n| | ≤ |n_q − n|, and the cone term is the same
    // f32 computation on both sides.
    let form = LyapunovForm::Cone { slope: 3.0 };
    let cone_arrays = ModelArrays { lyapunov_form: form, ..arrays.clone() };
    let q = QuantEval::new(&cone_arrays).expect("valid nets");
    let cone = measure(&q, &VFunction { net: v, form }, &pi, &test).expect("in box");
    assert!(cone.v_max <= err.v_max + 1e-5, "cone {cone:?} against network {err:?}");
}

#[test]
fn largest_weight_of_each_channel_is_127() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let v = Mlp::new(&[14, 16, 1], Activation::Relu, Activation::Identity, &mut rng);
    let bx = point_box();
    let calib = bx.sample_matrix(&mut rng, 1000);
    let net = quantize_net("lyapunov", &v, &bx.inv_step(), &calib, QuantizeConfig::default())
        .expect("quantizes");
    for layer in &net.0 {
        for row in layer.weights.chunks_exact(usize::from(layer.inputs)) {
            let max = row.iter().map(|&b| (b as i8).unsigned_abs()).max();
            assert_eq!(max, Some(127));
        }
    }
}

#[test]
fn out_of_box_state_is_an_error_not_a_saturation() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let v = Mlp::new(&[14, 8, 1], Activation::Relu, Activation::Identity, &mut rng);
    let pi = Mlp::new(&[14, 8, 2], Activation::Relu, Activation::Tanh, &mut rng);
    let bx = point_box();
    let calib = bx.sample_matrix(&mut rng, 100);
    let arrays = arrays(&v, &pi, &bx, &calib);
    let q = QuantEval::new(&arrays).expect("valid nets");
    let mut x = calib.row(0).to_vec();
    x[0] = 1.1;
    assert!(matches!(q.value(&x), Err(CertifyError::Input { dim: 0, .. })));
}

#[test]
fn tanh_hidden_layers_are_rejected() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let v = Mlp::new(&[2, 8, 1], Activation::Tanh, Activation::Identity, &mut rng);
    let calib = Matrix::zeros(1, 2);
    let err = quantize_net("lyapunov", &v, &[100.0, 100.0], &calib, QuantizeConfig::default());
    assert!(matches!(err, Err(CertifyError::Unsupported { net: "lyapunov", .. })));
}

#[test]
fn large_bias_widens_the_channel_scale() {
    let dense = Dense { inputs: 2, outputs: 1, weight: vec![1e-6, -1e-6], bias: vec![50.0] };
    let out = Dense { inputs: 1, outputs: 1, weight: vec![1.0], bias: vec![0.0] };
    let v =
        Mlp { layers: vec![dense, out], hidden: Activation::Relu, output: Activation::Identity };
    let calib = Matrix::from_rows(2, 2, vec![0.5, 0.5, -0.5, 0.2]);
    let net = quantize_net("lyapunov", &v, &[254.0, 254.0], &calib, QuantizeConfig::default())
        .expect("quantizes");
    let bias = i32::from_le_bytes(net.0[0].bias[..4].try_into().expect("4 bytes"));
    assert!(bias.abs() <= 1 << 30, "bias {bias}");
}

/// The monitor's V of its chosen sink, in the cone form, is bit for bit the value the
/// certification computes for the same observation.
#[test]
fn the_monitor_forms_v_as_the_certification_does() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (v, pi) = point_nets(&mut rng);
    let bx = point_box();
    let calib = bx.sample_matrix(&mut rng, 5_000);
    let mut arrays = arrays(&v, &pi, &bx, &calib);
    arrays.lyapunov_form = LyapunovForm::Cone { slope: 3.0 };
    let keys: Vec<f32> = (1..=64).map(|k| k as f32 * 0.5).collect();
    let radii: Vec<f32> = keys.iter().map(|k| (k / 3.0).min(0.5)).collect();
    arrays.set_table(&keys, &radii);
    let q = QuantEval::new(&arrays).expect("valid nets");
    let model = arrays.view();
    let config = monitor_core::SearchConfig { step: 0.02, candidates: 10 };
    let mut monitor = monitor_core::Monitor::<'_, 4, 10, 64>::new(&model, config).expect("valid");
    monitor
        .set_path(&[monitor_core::Point::new(0.0, 0.0), monitor_core::Point::new(1.0, 0.0)])
        .unwrap();
    let position = monitor_core::Point::new(-0.05, 0.02);
    let mut x = bx.sample_matrix(&mut rng, 1).data;
    let input = monitor_core::StepInput { position, intrinsic: &x[2..], hazards: &[] };
    let out = monitor.step(&input);
    let sink = out.decision.sink;
    assert!(out.decision.level.is_some(), "{out:?}");
    (x[0], x[1]) = (sink.x - position.x, sink.y - position.y);
    assert_eq!(q.value(&x).expect("in the box").to_bits(), out.telemetry.v.to_bits());
}
