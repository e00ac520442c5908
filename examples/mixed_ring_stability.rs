//! The stability of Sugiyama's ring (22 vehicles on 230 m) of optimal-velocity drivers
//! (Helbing & Tilch's V, γ = 0.9; `HUMAN=cosine`: Orosz et al.'s V, γ = 0.6) against the number k of them replaced by the seed's closed-loop controller
//! (scenarios/ring-experiment.toml and scenarios/mixed-ring.toml), from the dense theory of a
//! mixed ring (phcf_theory::mixed): the equilibrium speed and gaps, max Re λ and the verdict
//! for k = 0, 1, …, the controlled vehicles spread evenly around the ring.
//!
//! `cargo run --release --example mixed_ring_stability -- [γ T ℓ [k_max]]` (default: the
//! controller of scenarios/mixed-ring.toml); `ALPHA`, `BETA` set the shared α and β (0).
use phcf_core::{Control, Fleet, Model, SpeedFunction, Vehicle};
use phcf_theory::mixed::Ring;

fn main() {
    let args: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().expect("a number")).collect();
    let (gamma, time_gap, length) = match args[..] {
        [g, t, l, ..] => (g, t, l),
        _ => (2.0, 4.0, 5.0),
    };
    let k_max = args.get(3).map_or(6, |&k| k as usize);
    let n = 22;
    // scenarios/ring-experiment.toml: α = β = 0, γ = 0.6, Orosz et al.'s cosine V.
    let human = match std::env::var("HUMAN").as_deref() {
        Ok("cosine") => Control::feedback(0.6, SpeedFunction::cosine(30.0, 5.0, 35.0).unwrap()),
        _ => Control::feedback(0.9, SpeedFunction::tanh(6.75, 7.91, 0.13, 1.57, 5.0).unwrap()),
    }
    .unwrap();
    let env = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse().expect("a number"));
    let (alpha, beta) = (env("ALPHA", 0.0), env("BETA", 0.0));
    let model = Model::new(n, 230.0, alpha, beta, 0.1, human).unwrap();
    let acc = Control::closed_loop(gamma, time_gap, length).unwrap();
    println!("controller γ = {gamma}, T = {time_gap}, ℓ = {length}");
    println!(
        "{:>3} {:>10} {:>10} {:>10} {:>12} {:>10} {:>10}",
        "k", "v*", "h human", "h acc", "max Re λ", "verdict", "acc share"
    );
    for k in 0..=k_max {
        // Spread: vehicle ⌊i N/k⌋ for i < k.
        let controlled: Vec<usize> = (0..k).map(|i| i * n / k.max(1)).collect();
        let vehicles = (0..n)
            .map(|i| {
                if controlled.contains(&i) {
                    Vehicle { class: 1, control: acc, sigma: 0.1 }
                } else {
                    Vehicle { class: 0, control: human, sigma: 0.1 }
                }
            })
            .collect();
        let fleet = Fleet::new(vec!["human".into(), "automated".into()], vehicles).unwrap();
        let ring = match Ring::of(&model, &fleet, None) {
            Ok(r) => r,
            Err(e) => {
                println!("{k:>3} {e}");
                continue;
            }
        };
        let s = ring.spectrum();
        let eq = ring.equilibrium();
        let mean = |c: usize| {
            let g: Vec<f64> = fleet.members(c).map(|i| eq.gaps()[i]).collect();
            if g.is_empty() { f64::NAN } else { g.iter().sum::<f64>() / g.len() as f64 }
        };
        let verdict = if s.stable {
            "stable"
        } else if s.marginal {
            "marginal"
        } else {
            "UNSTABLE"
        };
        println!(
            "{k:>3} {:>10.4} {:>10.4} {:>10.4} {:>12.6} {:>10} {:>10.4}",
            eq.speed(),
            mean(0),
            mean(1),
            s.max_re_lambda,
            verdict,
            s.weights[1].share
        );
    }
}
