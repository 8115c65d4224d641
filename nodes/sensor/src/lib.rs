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
        if let Some((f, v)) = unrep_msgs::first_non_finite(&out) {
            return Err(NodeError::new(
                Self::NAME,
                time,
                format!("output `{f}` is {v}"),
            ));
        }
        Ok(out)
    }
}
