//! Issue 24's two optimal-velocity functions in their published forms: a run of each (the
//! shipped ring experiment with Helbing & Tilch's tanh, and the same ring with Orosz et al.'s
//! cosine) gives the same bytes under every kernel, and `phcf theory` of the shipped ring
//! experiment says what its file says.

use crate::util::{bits, phcf_ok, read, scenario, temp_dir};

/// Orosz et al.'s cosine in place of the tanh (`--set`s of a kind switch).
const COSINE: [&str; 7] = [
    "control.function=cosine",
    "control.max_speed=30",
    "control.h_st=5",
    "control.h_go=35",
    "control.gamma=1.4",
    "time.dt=0.05",
    "analysis.collision_gap=3",
];

/// Every kernel (scalar, portable, avx2, avx512 where the host has it, the best) gives the same
/// bytes on the ring experiment under each function, under the paper's scheme and BAOAB, from a
/// perturbed start.
#[test]
fn every_kernel_gives_identical_files_for_tanh_and_cosine() {
    let dir = temp_dir("speed-functions");
    let tanh: &[&str] = &[];
    for (name, sets) in [("tanh", tanh), ("cosine", &COSINE[..])] {
        for scheme in ["euler-maruyama", "baoab"] {
            let mut reference = None;
            for kernel in ["scalar", "portable", "avx2", "avx512", "best"] {
                if matches!(kernel, "avx2" | "avx512")
                    && phcf_core::Isa::from_name(kernel).is_none()
                {
                    eprintln!("{name} {scheme}: this host has no {kernel}, skipped");
                    continue;
                }
                let out = dir.join(format!("{name}-{scheme}-{kernel}"));
                let path = scenario("ring-experiment");
                let mut args: Vec<String> = ["run", path.to_str().unwrap(), "--replicas", "20"]
                    .iter()
                    .map(|s| s.to_string())
                    .chain(["--quiet".into(), "--out".into(), out.to_str().unwrap().into()])
                    .collect();
                let scheme_set = format!("time.scheme={scheme}");
                let all = [
                    "time.horizon=20",
                    "analysis.stationary_from=10",
                    "initial.mode=2",
                    "initial.amplitude=1.5",
                ];
                for s in all.iter().chain(sets).chain([&scheme_set.as_str()]) {
                    args.extend(["--set".to_string(), s.to_string()]);
                }
                if name == "cosine" {
                    for k in ["v1", "v2", "c1", "c2", "l_c"] {
                        args.extend(["--unset".to_string(), format!("control.{k}")]);
                    }
                }
                let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_phcf"));
                if kernel != "best" {
                    cmd.env("PHCF_KERNEL", kernel);
                }
                let o = cmd.args(&args).output().expect("phcf runs");
                assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
                let files: Vec<_> = ["timeseries.parquet", "summary.parquet", "histograms.parquet"]
                    .iter()
                    .map(|f| bits(&read(&out, f).0))
                    .collect();
                match &reference {
                    None => reference = Some(files),
                    Some(r) => {
                        assert!(r == &files, "{name} {scheme}: {kernel} differs from scalar")
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The figures the shipped file states: V(h*) = 1.24 m/s, V'(h*) = 0.529 1/s, max Re λ =
/// 0.0049 1/s (unstable), the dominant mode j = 2 with c_2 = −3.94 m/s = −14.2 km/h and the
/// long waves at −4.29 m/s.
#[test]
fn the_ring_experiment_is_what_its_file_says() {
    let path = scenario("ring-experiment");
    let o = phcf_ok(&["theory", path.to_str().unwrap(), "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    let l = &v["linearisation"];
    assert!((f(&l["speed"]) - 1.2389).abs() < 1e-4 && (f(&l["slope"]) - 0.5291).abs() < 1e-4);
    assert_eq!(v["stable"], false);
    assert!((f(&v["max_re_lambda"]) - 0.004941).abs() < 1e-6, "{}", v["max_re_lambda"]);
    let w = &v["waves"];
    assert_eq!(w["dominant_mode"], 2);
    assert!((f(&w["dominant_speed"]) * 3.6 + 14.18).abs() < 0.01, "{}", w["dominant_speed"]);
    assert!((f(&w["long_wave_speed"]) + 4.293).abs() < 1e-3);
}

/// scenarios/mixed-ring.toml's table: the dense theory of the ring with k of the seed's
/// controllers, spread, is unstable for k = 0 and 1 and stable from k = 2 on, at the values the
/// file states.
#[test]
fn the_mixed_ring_is_what_its_file_says() {
    let path = scenario("mixed-ring");
    let want = [0.00494, 0.00019, -0.00211, -0.00399, -0.00549];
    for (k, want) in want.iter().enumerate() {
        let set = format!("fleet.automated.count={k}");
        let o = phcf_ok(&["theory", path.to_str().unwrap(), "--set", &set, "--format", "json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let max = v["max_re_lambda"].as_f64().unwrap();
        assert!((max - want).abs() < 5e-6, "k = {k}: max Re λ = {max}, the file says {want}");
        assert_eq!(v["stable"], k >= 2, "k = {k}");
    }
}
