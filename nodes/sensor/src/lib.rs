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

/// Where the separations are measured from: the control ship's midships
/// and the course of the frame (a group's replenishment course) and the
/// rate it turns at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guide {
    pub north_ft: f64,
    pub east_ft: f64,
    pub course_rad: f64,
    pub course_rate_rad_s: f64,
}

impl Sensor {
    /// The measurement of `ship` from `guide` (Ch. III E: the guide's
    /// position plus gaussian noise). The separations are in the frame of
    /// the guide's course; the heading is reported in that frame too,
    /// plus the scenario's base course, so that a controller steering
    /// relative to the base course steers relative to the guide's; the yaw
    /// rate likewise, less the frame's turn rate (the rate of the heading
    /// reported). In a two-ship scenario the two courses are one and the
    /// heading and yaw rate are the gyro's.
    pub fn measure(&mut self, time: SimTime, ship: &ShipState, guide: Guide) -> Measurement {
        // Two draws every step (north, east), also when the variance is 0.
        let noise_n = self.noise.sample(&mut self.rng);
        let noise_e = self.noise.sample(&mut self.rng);
        let (est_n, est_e) = (guide.north_ft + noise_n, guide.east_ft + noise_e);
        let (dn, de) = (ship.x_north_ft - est_n, ship.y_east_ft - est_e);
        let (s, c) = guide.course_rad.sin_cos();
        let base = self.scenario.scenario.supply.course_deg.to_radians();
        Measurement {
            time,
            sep_long_ft: dn * c + de * s,
            sep_lat_ft: -dn * s + de * c,
            heading_rad: ship.heading_rad - (guide.course_rad - base),
            surge_fps: ship.surge_fps,
            yaw_rate_rad_s: ship.yaw_rate_rad_s - guide.course_rate_rad_s,
        }
    }

    /// The two-ship guide at `t_s`: the supply ship on its track.
    pub fn track_guide(&self, t_s: f64) -> Guide {
        let (north_ft, east_ft) = geometry::supply_position_ft(&self.scenario, t_s);
        Guide {
            north_ft,
            east_ft,
            course_rad: self.scenario.scenario.supply.course_deg.to_radians(),
            course_rate_rad_s: 0.0,
        }
    }
}

impl Node for Sensor {
    const NAME: &'static str = "sensor";
    type Input = ShipState;
    type Output = Measurement;

    fn step(&mut self, time: SimTime, ship: &ShipState) -> Result<Measurement, NodeError> {
        // Separation of the receiver from the estimated supply ship, in the
        // supply ship's base-course frame.
        let guide = self.track_guide(ship.time.t_s());
        let out = self.measure(time, ship, guide);
        unrep_msgs::finite_or_fail(Self::NAME, time, "output", out)
    }
}
