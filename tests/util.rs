//! Helpers: run the `phcf` binary, read its Parquet back.

use phcf_core::{Control, Model};
use phcf_output::{Column, Table, read_table};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The closed loop of the seed's Fig. 3 (α = 0.5, β = 1, σ = 1, γ = T = 1, ℓ = 5) on its ring
/// of N = 20, L = 141 (the shipped `closed-loop` scenario).
pub fn fig3() -> Model {
    Model::new(20, 141.0, 0.5, 1.0, 1.0, Control::closed_loop(1.0, 1.0, 5.0).unwrap()).unwrap()
}

/// Fig. 3's closed loop on a ring of `n` at its gap h* = 7.05 (L = 7.05 n).
pub fn fig3_ring(n: usize) -> Model {
    let c = Control::closed_loop(1.0, 1.0, 5.0).unwrap();
    Model::new(n, 7.05 * n as f64, 0.5, 1.0, 1.0, c).unwrap()
}

/// A fresh temporary folder for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phcf-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The shipped scenario file `name`.
pub fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(format!("{name}.toml"))
}

/// Runs `phcf` with `args`.
pub fn phcf(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_phcf")).args(args).output().expect("phcf runs")
}

/// Runs `phcf` with `args` and asserts success.
pub fn phcf_ok(args: &[&str]) -> Output {
    let out = phcf(args);
    assert!(out.status.success(), "phcf {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    out
}

/// The arguments of a small run of Fig. 3's closed loop into `out`: 300 replicas of the seed
/// `seed`, the `sets` (`table.key=value`), then δt = 0.05 to T = 10 recorded every 0.5 with the
/// window from 5, quiet, and the `extra` flags last.
pub fn small_run_args(out: &Path, seed: &str, sets: &[&str], extra: &[&str]) -> Vec<String> {
    let sc = scenario("closed-loop");
    let mut a: Vec<String> = ["run", sc.to_str().unwrap(), "--replicas", "300", "--seed", seed]
        .map(String::from)
        .to_vec();
    let grid = ["time.dt=0.05", "time.horizon=10", "time.record_every=0.5"];
    for set in sets.iter().chain(&grid).chain(&["analysis.stationary_from=5"]) {
        a.extend(["--set".to_string(), set.to_string()]);
    }
    a.extend(["--quiet", "--out", out.to_str().unwrap()].map(String::from));
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// `phcf merge` of the shard folders `shards` into `out`, which must succeed.
pub fn merge_ok(shards: &[PathBuf], out: &Path) {
    let mut m = vec!["merge"];
    m.extend(shards.iter().map(|p| p.to_str().unwrap()));
    m.extend(["--out", out.to_str().unwrap()]);
    phcf_ok(&m);
}

/// Reads a Parquet file of a run folder.
pub fn read(dir: &Path, file: &str) -> (Table, BTreeMap<String, String>) {
    read_table(&dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
}

/// The f64 column `name`.
pub fn f64s<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    match t.column(name) {
        Some(Column::F64(v)) => v,
        other => panic!("column {name}: {other:?}"),
    }
}

/// The string column `name`.
pub fn strs<'a>(t: &'a Table, name: &str) -> &'a [String] {
    match t.column(name) {
        Some(Column::Utf8(v)) => v,
        other => panic!("column {name}: {other:?}"),
    }
}

/// Every column of a table with floats as bit patterns: (name, numbers, texts) per column.
pub type Bits = Vec<(String, Vec<u64>, Vec<String>)>;

/// Every column of a table with floats as bit patterns, for bit-for-bit comparisons.
pub fn bits(t: &Table) -> Bits {
    t.columns
        .iter()
        .map(|(name, c)| {
            let (nums, text): (Vec<u64>, Vec<String>) = match c {
                Column::F64(v) => (v.iter().map(|x| x.to_bits()).collect(), vec![]),
                Column::OptF64(v) => {
                    (v.iter().map(|x| x.map_or(u64::MAX - 1, f64::to_bits)).collect(), vec![])
                }
                Column::U64(v) => (v.clone(), vec![]),
                Column::U32(v) => (v.iter().map(|&x| u64::from(x)).collect(), vec![]),
                Column::Utf8(v) => (vec![], v.clone()),
                Column::OptUtf8(v) => (
                    vec![],
                    v.iter().map(|s| s.clone().unwrap_or_else(|| "\0null".into())).collect(),
                ),
            };
            (name.clone(), nums, text)
        })
        .collect()
}

/// The rows of `timeseries` for `observable`: (t, count, mean, variance).
pub fn series(t: &Table, observable: &str) -> Vec<(f64, u64, f64, f64)> {
    let count = match t.column("count") {
        Some(Column::U64(v)) => v,
        other => panic!("count: {other:?}"),
    };
    let (ts, mean, var) = (f64s(t, "t"), f64s(t, "mean"), f64s(t, "variance"));
    strs(t, "observable")
        .iter()
        .enumerate()
        .filter(|(_, o)| *o == observable)
        .map(|(i, _)| (ts[i], count[i], mean[i], var[i]))
        .collect()
}

/// The summary row `quantity`: (estimate, std_error, theory, z).
pub fn quantity(t: &Table, quantity: &str) -> (f64, f64, Option<f64>, Option<f64>) {
    let i = strs(t, "quantity").iter().position(|q| q == quantity).expect(quantity);
    let opt = |name: &str| match t.column(name) {
        Some(Column::OptF64(v)) => v[i],
        other => panic!("{name}: {other:?}"),
    };
    (f64s(t, "estimate")[i], f64s(t, "std_error")[i], opt("theory"), opt("z"))
}

/// The `theory_kind` of the summary row `quantity`.
pub fn theory_kind(t: &Table, quantity: &str) -> Option<String> {
    let i = strs(t, "quantity").iter().position(|q| q == quantity).expect(quantity);
    match t.column("theory_kind") {
        Some(Column::OptUtf8(v)) => v[i].clone(),
        other => panic!("theory_kind: {other:?}"),
    }
}

/// FNV-1a (64 bit), fed bytes and columns: floats by their bit patterns, strings by their UTF-8
/// bytes with a terminator, null with a marker (the encoding of the value-stability digests).
pub struct Fnv(pub u64);

impl Default for Fnv {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv {
    /// The FNV-1a offset basis.
    pub fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    /// Feeds `bytes`.
    pub fn eat(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feeds every value of `column`.
    pub fn column(&mut self, column: &Column) {
        match column {
            Column::F64(v) => v.iter().for_each(|x| self.eat(&x.to_bits().to_le_bytes())),
            Column::OptF64(v) => v.iter().for_each(|x| match x {
                Some(x) => self.eat(&x.to_bits().to_le_bytes()),
                None => self.eat(b"null"),
            }),
            Column::U64(v) => v.iter().for_each(|x| self.eat(&x.to_le_bytes())),
            Column::U32(v) => v.iter().for_each(|x| self.eat(&x.to_le_bytes())),
            Column::Utf8(v) => v.iter().for_each(|s| {
                self.eat(s.as_bytes());
                self.eat(&[0]);
            }),
            Column::OptUtf8(v) => v.iter().for_each(|s| match s {
                Some(s) => {
                    self.eat(s.as_bytes());
                    self.eat(&[0]);
                }
                None => self.eat(b"null"),
            }),
        }
    }
}

/// Starts `phcf` with `args` in the background, its stdout and stderr discarded.
pub fn spawn_quiet(args: &[String]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_phcf"));
    c.args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().expect("phcf starts")
}

/// Starts `phcf` with `args` (a run writing to `out`), waits up to `wait` for the run's first
/// checkpoint, then sends it `signal` (`-INT`, `-KILL`) and waits for it to end. Whether the
/// checkpoint was there when the signal went out.
pub fn interrupt_at_checkpoint(args: &[String], out: &Path, signal: &str, wait: Duration) -> bool {
    let mut child = spawn_quiet(args);
    let checkpoint = out.join(".phcf-work").join("checkpoint.bin");
    let start = Instant::now();
    while !checkpoint.exists() && start.elapsed() < wait {
        std::thread::sleep(Duration::from_millis(5));
    }
    let seen = checkpoint.exists();
    let _ = Command::new("kill").args([signal, &child.id().to_string()]).status();
    let _ = child.wait().unwrap();
    seen
}

/// `phcf run --resume out --quiet`, which must succeed.
pub fn resume_ok(out: &Path) {
    let resumed = phcf(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
}
