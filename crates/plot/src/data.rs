//! The data of the run-folder figures, read and checked before anything is drawn: one
//! replica's trajectories (`trajectories.parquet`), its time series (`replicas.parquet`, or
//! computed from its trajectories) and the final-time histograms (`histograms.parquet`).

use crate::error::{PlotError, bad_input};
use crate::folder::{Run, f64s, no_file, read, strs, u64s};
use phcf_output::schema;
use std::collections::BTreeMap;

/// The trajectories of one replica, per vehicle: (t, position, speed) in time order.
pub(crate) struct Trajectories {
    pub(crate) replica: u64,
    pub(crate) vehicles: Vec<Vec<(f64, f64, f64)>>,
}

impl Trajectories {
    pub(crate) fn read(run: &Run, replica: u64) -> Result<Trajectories, PlotError> {
        let file = schema::TRAJECTORIES_FILE;
        if !run.dir.join(file).is_file() {
            return Err(no_file(run, file, "--trajectories K", "the space-time diagram"));
        }
        let (t, _) = read(&run.dir, file)?;
        let reps = u64s(&t, file, "replica")?;
        let veh = u64s(&t, file, "vehicle")?;
        let (ts, pos, speed) =
            (f64s(&t, file, "t")?, f64s(&t, file, "position")?, f64s(&t, file, "speed")?);
        let kept = reps.iter().max().map_or(0, |&m| m + 1);
        let n = run.scenario.model.vehicles();
        let mut vehicles = vec![Vec::new(); n];
        for i in (0..t.num_rows()).filter(|&i| reps[i] == replica) {
            let v = veh[i] as usize;
            if !(1..=n).contains(&v) {
                return Err(bad_input(format!("{file}: vehicle {v} outside 1..={n}")));
            }
            vehicles[v - 1].push((ts[i], pos[i], speed[i]));
        }
        if t.num_rows() == 0 {
            return Err(bad_input(format!(
                "--replica {replica}: {} holds no trajectories (a shard keeps only its own \
                 replicas): plot the folder of the run or shard that holds replica {replica}, \
                 or run with --trajectories {}",
                run.dir.join(file).display(),
                replica + 1
            )));
        }
        if vehicles[0].is_empty() {
            return Err(bad_input(format!(
                "--replica {replica}: {} holds the trajectories of replicas 0..{kept}: pass a \
                 replica below {kept} or run with --trajectories {}",
                run.dir.join(file).display(),
                replica + 1
            )));
        }
        for v in &mut vehicles {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        Ok(Trajectories { replica, vehicles })
    }
}

/// The observables of one replica from `replicas.parquet`.
pub(crate) struct Series {
    pub(crate) replica: u64,
    pub(crate) t: Vec<f64>,
    pub(crate) mean_speed: Vec<f64>,
    pub(crate) speed_variance: Vec<f64>,
    pub(crate) vehicle_speed: Vec<f64>,
}

impl Series {
    /// From `replicas.parquet`, else from the trajectories of the replica.
    pub(crate) fn read(run: &Run, replica: u64) -> Result<Series, PlotError> {
        let file = schema::REPLICAS_FILE;
        if !run.dir.join(file).is_file() {
            let traj = run.dir.join(schema::TRAJECTORIES_FILE).is_file();
            return match Trajectories::read(run, replica) {
                Ok(tr) => Ok(Series::of_trajectories(&tr)),
                Err(e) if traj => Err(e),
                Err(_) => Err(bad_input(format!(
                    "{}: no {file} nor {}: run with --per-replica or --trajectories {} to draw \
                     the time series of replica {replica}",
                    run.dir.display(),
                    schema::TRAJECTORIES_FILE,
                    replica + 1
                ))),
            };
        }
        let (t, _) = read(&run.dir, file)?;
        let reps = u64s(&t, file, "replica")?;
        let cols = [
            f64s(&t, file, "t")?,
            f64s(&t, file, "mean_speed")?,
            f64s(&t, file, "speed_variance")?,
            f64s(&t, file, "vehicle_speed")?,
        ];
        let mut rows: Vec<[f64; 4]> = (0..t.num_rows())
            .filter(|&i| reps[i] == replica)
            .map(|i| [cols[0][i], cols[1][i], cols[2][i], cols[3][i]])
            .collect();
        if rows.is_empty() {
            return Err(bad_input(format!(
                "--replica {replica}: not in {}",
                run.dir.join(file).display()
            )));
        }
        rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
        Ok(Series {
            replica,
            t: col(0),
            mean_speed: col(1),
            speed_variance: col(2),
            vehicle_speed: col(3),
        })
    }

    /// p̄ = (1/N) Σ pₙ, V = (1/(N − 1)) Σ (pₙ − p̄)² and p₁ at every record time of a kept
    /// trajectory (docs/DESIGN.md, the observables; the engine's values up to rounding).
    pub(crate) fn of_trajectories(tr: &Trajectories) -> Series {
        let n = tr.vehicles.len();
        let records = tr.vehicles.iter().map(Vec::len).min().unwrap_or(0);
        let mut s = Series {
            replica: tr.replica,
            t: Vec::with_capacity(records),
            mean_speed: Vec::with_capacity(records),
            speed_variance: Vec::with_capacity(records),
            vehicle_speed: Vec::with_capacity(records),
        };
        for k in 0..records {
            let speeds = tr.vehicles.iter().map(|v| v[k].2);
            let mean = speeds.clone().sum::<f64>() / n as f64;
            let var = speeds.map(|p| (p - mean) * (p - mean)).sum::<f64>() / (n as f64 - 1.0);
            s.t.push(tr.vehicles[0][k].0);
            s.mean_speed.push(mean);
            s.speed_variance.push(var);
            s.vehicle_speed.push(tr.vehicles[0][k].2);
        }
        s
    }
}

/// One histogram of `histograms.parquet`: (bin_lo, bin_hi, density) per bin.
pub(crate) struct Histogram {
    pub(crate) bins: Vec<(f64, f64, f64)>,
    pub(crate) count: u64,
}

/// The final-time histograms, and the KS distance of p̄ from `summary.parquet` if present.
pub(crate) struct Histograms {
    pub(crate) by_observable: BTreeMap<String, Histogram>,
    pub(crate) ks: Option<(f64, f64)>,
}

impl Histograms {
    pub(crate) fn read(run: &Run) -> Result<Histograms, PlotError> {
        let file = schema::HISTOGRAMS_FILE;
        if !run.dir.join(file).is_file() {
            return Err(no_file(run, file, "a current phcf", "the limit laws"));
        }
        let (t, _) = read(&run.dir, file)?;
        let obs = strs(&t, file, "observable")?;
        let (lo, hi) = (f64s(&t, file, "bin_lo")?, f64s(&t, file, "bin_hi")?);
        let dens = f64s(&t, file, "density")?;
        let count = u64s(&t, file, "count")?;
        let mut by_observable: BTreeMap<String, Histogram> = BTreeMap::new();
        for i in 0..t.num_rows() {
            let h = by_observable
                .entry(obs[i].clone())
                .or_insert_with(|| Histogram { bins: Vec::new(), count: 0 });
            h.bins.push((lo[i], hi[i], dens[i]));
            h.count += count[i];
        }
        let ks = if run.dir.join(schema::SUMMARY_FILE).is_file() {
            let file = schema::SUMMARY_FILE;
            let (s, _) = read(&run.dir, file)?;
            let q = strs(&s, file, "quantity")?;
            let (est, se) = (f64s(&s, file, "estimate")?, f64s(&s, file, "std_error")?);
            q.iter().position(|q| q == "mean_speed_ks").map(|i| (est[i], se[i]))
        } else {
            None
        };
        Ok(Histograms { by_observable, ks })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_series_of_a_trajectory_are_the_observables_of_its_speeds() {
        // Three vehicles, two record times; speeds (1, 2, 6) and (0, 0, 3):
        // p̄ = 3 and 1, V = ((−2)² + (−1)² + 3²)/2 = 7 and (1 + 1 + 4)/2 = 3, p₁ = 1 and 0.
        let at = |t: f64, p: f64| (t, 0.0, p);
        let tr = Trajectories {
            replica: 4,
            vehicles: vec![
                vec![at(0.0, 1.0), at(0.5, 0.0)],
                vec![at(0.0, 2.0), at(0.5, 0.0)],
                vec![at(0.0, 6.0), at(0.5, 3.0)],
            ],
        };
        let s = Series::of_trajectories(&tr);
        assert_eq!(s.replica, 4);
        assert_eq!(s.t, [0.0, 0.5]);
        assert_eq!(s.mean_speed, [3.0, 1.0]);
        assert_eq!(s.speed_variance, [7.0, 3.0]);
        assert_eq!(s.vehicle_speed, [1.0, 0.0]);
    }
}
