//! # unrep-sensor: the receiving ship's bridge picture
//!
//! Ch. III E: the supply ship is taken to run ideally at base course and
//! speed; gaussian white noise of the scenario's variance (5, 10, 20 ft^2 for
//! sea states 0, 3, 6; Ch. II C4) is added to both coordinates of that
//! estimate, modelling radar error and the supply ship's motion in a seaway.
//! Heading, speed and yaw rate come from gyro and log, noise-free.
//! Input at step k: the ship state of step k-1.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use unrep_msgs::{
    geometry, rng, Measurement, Node, NodeError, ResolvedScenario, ShipState, SimTime,
};

#[derive(Debug, Clone)]
pub struct Sensor {
    scenario: ResolvedScenario,
    rng: ChaCha8Rng,
    noise: Normal<f64>,
}

impl Sensor {
    pub fn new(s: &ResolvedScenario) -> Sensor {
        let mut rng = ChaCha8Rng::from_seed(rng::chacha_seed(s.seed()));
        rng.set_stream(rng::STREAM_SENSOR);
        Sensor {
            noise: Normal::new(0.0, s.scenario.noise.position_variance_ft2.sqrt())
                .expect("validated"),
            rng,
            scenario: s.clone(),
        }
    }
}

/// The sensor's snapshot: its noise generator (ChaCha8 key, stream and
/// position in it).
impl unrep_msgs::Snapshot for Sensor {
    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.rng).expect("rng state")
    }
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), unrep_msgs::SnapshotError> {
        self.rng = unrep_msgs::restore_as("sensor", state)?;
        Ok(())
    }
}

impl Node for Sensor {
    const NAME: &'static str = "sensor";
    type Input = ShipState;
    type Output = Measurement;

    fn step(&mut self, time: SimTime, ship: &ShipState) -> Result<Measurement, NodeError> {
        // Two draws every step (north, east), also when the variance is 0.
        let noise_n = self.noise.sample(&mut self.rng);
        let noise_e = self.noise.sample(&mut self.rng);
        let t = ship.time.t_s();
        let (sn, se) = geometry::supply_position_ft(&self.scenario, t);
        let (est_n, est_e) = (sn + noise_n, se + noise_e);
        // Separation of the receiver from the estimated supply ship, in the
        // supply ship's base-course frame.
        let (long, lat) = geometry::separation_ft(
            &self.scenario,
            0.0,
            ship.x_north_ft - est_n,
            ship.y_east_ft - est_e,
        );
        let out = Measurement {
            time,
            sep_long_ft: long,
            sep_lat_ft: lat,
            heading_rad: ship.heading_rad,
            surge_fps: ship.surge_fps,
            yaw_rate_rad_s: ship.yaw_rate_rad_s,
        };
        unrep_msgs::finite_or_fail(Self::NAME, time, "output", out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::config::load_scenario;

    fn scenario(name: &str, seed: u64) -> ResolvedScenario {
        let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../config/scenarios/{name}.toml"));
        load_scenario(&f, None, Some(seed)).unwrap()
    }

    fn errors(s: &ResolvedScenario) -> (Vec<f64>, Vec<f64>) {
        let mut sensor = Sensor::new(s);
        let ship = ShipState {
            x_north_ft: -1234.5,
            y_east_ft: 98.7,
            ..Default::default()
        };
        let (mut el, mut et) = (vec![], vec![]);
        for k in 0..18_000u64 {
            let m = sensor
                .step(
                    SimTime {
                        step: k,
                        t_ns: k as i64 * 50_000_000,
                    },
                    &ShipState {
                        time: SimTime::default(),
                        ..ship
                    },
                )
                .unwrap();
            el.push(m.sep_long_ft - (-1234.5));
            et.push(m.sep_lat_ft - 98.7);
        }
        (el, et)
    }

    #[test]
    fn noise_has_the_scenario_variance() {
        // unrep-noise: variance 20 ft^2 on each coordinate (Ch. V).
        let (el, et) = errors(&scenario("unrep-noise", 1));
        for e in [el, et] {
            let n = e.len() as f64;
            let mean = e.iter().sum::<f64>() / n;
            let var = e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
            // 18000 samples: the variance estimate has a 1 % standard error.
            assert!((var - 20.0).abs() < 1.0, "variance {var}");
            assert!(mean.abs() < 0.15, "mean {mean}");
        }
    }

    #[test]
    fn no_noise_gives_the_exact_separation() {
        let (el, et) = errors(&scenario("unrep-calm", 1));
        assert!(el.iter().chain(et.iter()).all(|e| e.abs() < 1e-9));
    }
}
