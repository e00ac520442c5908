//! The output folder: schemas, metadata, provenance, never overwriting a result.

use crate::util::*;
use phcf_output::schema;

#[test]
fn files_have_the_design_schema_and_metadata() {
    let dir = temp_dir("schema");
    let out = dir.join("run");
    phcf_ok(&[
        "run",
        scenario("open-loop").to_str().unwrap(),
        "--replicas",
        "70",
        "--seed",
        "9",
        "--set",
        "time.horizon=1",
        "--set",
        "analysis.stationary_from=0.5",
        "--trajectories",
        "2",
        "--per-replica",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let files = [
        (schema::TIMESERIES_FILE, schema::TIMESERIES),
        (schema::SUMMARY_FILE, schema::SUMMARY),
        (schema::HISTOGRAMS_FILE, schema::HISTOGRAMS),
        (schema::TRAJECTORIES_FILE, schema::TRAJECTORIES),
        (schema::REPLICAS_FILE, schema::REPLICAS),
    ];
    for (file, sch) in files {
        let (table, meta) = read(&out, file);
        table.check(sch).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(meta["phcf.version"], env!("CARGO_PKG_VERSION"), "{file}");
        assert_eq!(meta["phcf.seed"], "9", "{file}");
        assert_eq!(meta["phcf.replicas"], "70", "{file}");
        assert_eq!(meta["phcf.shard"], "0/1", "{file}");
        let resolved: toml::Table = meta["phcf.scenario"].parse().expect("resolved TOML");
        let horizon = &resolved["time"]["horizon"];
        let horizon = horizon.as_float().or(horizon.as_integer().map(|h| h as f64));
        assert_eq!(horizon, Some(1.0), "{file}: --set applied");
        assert_eq!(resolved["ensemble"]["replicas"].as_integer(), Some(70), "{file}");
    }
    // Record times t = k · record_every computed as steps × δt: 0, 0.1, …, 1.0 for 6 observables.
    let (ts, _) = read(&out, schema::TIMESERIES_FILE);
    assert_eq!(ts.num_rows(), 11 * 6);
    let t = f64s(&ts, "t");
    assert_eq!(t[6 * 3], 300.0 * 0.001);
    assert_eq!(t[6 * 10], 1.0);
    let (traj, _) = read(&out, schema::TRAJECTORIES_FILE);
    assert_eq!(traj.num_rows(), 2 * 11 * 20, "replicas 0..2, 11 records, 20 vehicles");
    let (reps, _) = read(&out, schema::REPLICAS_FILE);
    assert_eq!(reps.num_rows(), 70 * 11);
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn an_existing_result_is_not_overwritten_without_force() {
    let dir = temp_dir("force");
    let out = dir.join("run");
    let args = |seed: &'static str| {
        vec![
            "run".to_string(),
            scenario("closed-loop").to_str().unwrap().to_string(),
            "--replicas".into(),
            "8".into(),
            "--seed".into(),
            seed.into(),
            "--set".into(),
            "time.horizon=0.5".into(),
            "--set".into(),
            "analysis.stationary_from=0".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_str().unwrap().to_string(),
        ]
    };
    let first = args("1");
    phcf_ok(&strs(&first));
    let before = std::fs::read(out.join(schema::TIMESERIES_FILE)).unwrap();
    let second = args("2");
    let refused = phcf(&strs(&second));
    assert_eq!(refused.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(msg.contains("--force") && msg.lines().count() == 1, "{msg}");
    assert_eq!(std::fs::read(out.join(schema::TIMESERIES_FILE)).unwrap(), before);
    let mut forced = strs(&second);
    forced.push("--force");
    phcf_ok(&forced);
    assert_ne!(std::fs::read(out.join(schema::TIMESERIES_FILE)).unwrap(), before);
    let (_, meta) = read(&out, schema::SUMMARY_FILE);
    assert_eq!(meta["phcf.seed"], "2");
}
