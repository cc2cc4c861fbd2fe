//! The C header compiles as C99 with every warning, and holds the bundle's bytes.

mod support;

use std::fmt::Write as _;
use std::process::Command;

use monitor_core::{Bundle, LayerOutput};

/// Every array in the order and with the names the generator uses.
fn expected(bundle: &Bundle<'_>) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (tag, net) in [("V", &bundle.model.lyapunov), ("PI", &bundle.model.policy)] {
        for (l, layer) in net.layers.iter().enumerate() {
            let mut push =
                |what: &str, bytes: &[u8]| out.push((format!("{tag}_L{l}_{what}"), bytes.to_vec()));
            push("WEIGHTS", layer.weights.bytes());
            push("BIAS", layer.bias.bytes());
            push("WEIGHT_SCALE", layer.weight_scale.bytes());
            if let LayerOutput::Requantize { multiplier, shift, .. } = layer.output {
                push("MULTIPLIER", multiplier.bytes());
                push("SHIFT", shift.bytes());
            }
        }
    }
    let m = &bundle.model;
    out.push(("INV_STEP".into(), m.scaling.inv_step.bytes().to_vec()));
    out.push(("KEYS".into(), m.table.keys.bytes().to_vec()));
    out.push(("RADII".into(), m.table.radii.bytes().to_vec()));
    out
}

#[test]
fn header_compiles_and_holds_the_arrays() {
    let bundle = support::point_like();
    let view = bundle.view();
    let header = codegen::c_header(&view, &codegen::Options::new("codegen p.mfnl --out p.rs"));
    let dir = std::env::temp_dir().join(format!("codegen-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("model.h"), &header).unwrap();
    let arrays = expected(&view);
    let mut main =
        String::from("#define MODEL_IMPLEMENTATION\n#include \"model.h\"\n#include <stdio.h>\n");
    main.push_str("static void dump(const char *n, const uint8_t *a, size_t len) {\n");
    main.push_str(
        "    printf(\"%s\", n);\n    for (size_t i = 0; i < len; i++) printf(\" %02x\", a[i]);\n",
    );
    main.push_str("    printf(\"\\n\");\n}\nint main(void) {\n");
    for (name, _) in &arrays {
        let _ = writeln!(main, "    dump(\"{name}\", {name}, sizeof {name});");
    }
    main.push_str(
        "    printf(\"%.9g %.9g\\n\", (double)V_ERROR_BOUND, (double)PI_L1_INPUT_SCALE);\n",
    );
    main.push_str("    return OBSERVATION_DIMS == 14 && PI_L2_OUTPUTS == 2 ? 0 : 1;\n}\n");
    std::fs::write(dir.join("main.c"), main).unwrap();
    let exe = dir.join("main");
    let compiled = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o"])
        .arg(&exe)
        .arg(dir.join("main.c"))
        .output();
    let Ok(compiled) = compiled else {
        eprintln!("no C compiler: header not compiled");
        return;
    };
    assert!(compiled.status.success(), "{}", String::from_utf8_lossy(&compiled.stderr));
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success());
    let stdout = String::from_utf8(run.stdout).unwrap();
    let mut lines = stdout.lines();
    for (name, bytes) in &arrays {
        let hex: String = bytes.iter().map(|b| format!(" {b:02x}")).collect();
        assert_eq!(lines.next().unwrap(), format!("{name}{hex}"));
    }
    let scalars: Vec<f32> = lines.next().unwrap().split(' ').map(|s| s.parse().unwrap()).collect();
    assert_eq!(scalars[0].to_bits(), view.model.v_error_bound.to_bits());
    assert_eq!(scalars[1].to_bits(), view.model.policy.layers[1].input_scale.to_bits());
    std::fs::remove_dir_all(&dir).unwrap();
}
