//! The 3D scene of a run, for Foxglove's 3D panel with no internet:
//! `foxglove.FrameTransform`s world -> supply -> receiver with every plant
//! state, and `foxglove.SceneUpdate`s with both hulls' waterline outlines,
//! the station marker and the separation lines.
//!
//! Frames follow Foxglove (REP 103): `world` is east-north-up at the map's
//! origin (the scenario's `[geo]` origin), a ship's frame is x forward, y to
//! port, z up, at midships. Lengths are metres, as Foxglove expects. The
//! simulation's own frames are north-east with headings clockwise from north
//! and separations in the supply ship's course frame, lateral positive to
//! starboard (`unrep_msgs::geometry::separation_ft`); the conversion is
//! `yaw = pi/2 - heading` and `y_port = -y_starboard`.

use crate::M_PER_FT;
use serde::Serialize;
use serde_json::json;
use unrep_msgs::{geometry, ResolvedScenario, ShipState};
use unrep_plant::hullform::HullForm;

/// Simulated time between scene updates of the hulls and station [ns]
/// (they move only with their frames; a late viewer gets them within 2 s).
pub const SHIPS_EVERY_NS: i64 = 2_000_000_000;
/// Simulated time between scene updates of the separation lines [ns].
pub const SEPARATION_EVERY_NS: i64 = 500_000_000;
/// Simulated time between transforms [ns]: 10 Hz, which Foxglove
/// interpolates between; every plant state would cost the recorder 10 % of
/// a lockstep run's wall time on two cores (docs/performance.md).
pub const TF_EVERY_NS: i64 = 100_000_000;

/// Frame names.
pub const WORLD: &str = "world";
pub const SUPPLY: &str = "supply";
pub const RECEIVER: &str = "receiver";

/// What the scene draws, fixed for a run.
pub struct Scene {
    receiver_outline_m: Vec<(f64, f64)>,
    supply_outline_m: Vec<(f64, f64)>,
    station_long_ft: f64,
    station_lat_ft: f64,
    lat_band_ft: f64,
    long_band_ft: f64,
    supply_course_rad: f64,
    next_ships_ns: i64,
    next_separation_ns: i64,
    next_tf_ns: i64,
}

/// A pose of a frame in its parent: translation (x, y) [m] and yaw about z [rad].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose2 {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
}

/// Foxglove's `time`.
#[derive(Serialize)]
pub struct Stamp {
    pub sec: u64,
    pub nsec: u64,
}

impl Stamp {
    pub fn of(t_ns: i64) -> Stamp {
        let t = t_ns.max(0) as u64;
        Stamp {
            sec: t / 1_000_000_000,
            nsec: t % 1_000_000_000,
        }
    }
}

#[derive(Serialize)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

impl Quat {
    /// A turn of `yaw_rad` about z.
    fn z(yaw_rad: f64) -> Quat {
        let (s, c) = (0.5 * yaw_rad).sin_cos();
        Quat {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

/// `foxglove.FrameTransform`, written with every plant state (a typed
/// struct: cheaper to encode than a JSON value on the recorder's path).
#[derive(Serialize)]
struct FrameTransform {
    timestamp: Stamp,
    parent_frame_id: &'static str,
    child_frame_id: &'static str,
    translation: Vec3,
    rotation: Quat,
}

/// The waterline outline in a ship's Foxglove frame, closed [m].
fn outline_m(form: &HullForm) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = form
        .waterline()
        .into_iter()
        .map(|(x, y_stbd)| (x * M_PER_FT, -y_stbd * M_PER_FT))
        .collect();
    if let Some(&first) = pts.first() {
        pts.push(first);
    }
    pts
}

/// A centimetre (drawing, not data: shorter JSON).
fn cm(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

// The scene's `foxglove.SceneUpdate` as typed structs, not `json!` values:
// the recorder builds one with every 2 Hz separation line, and a tree of
// maps per point cost it a tenth of its CPU (docs/performance.md). Fields
// are in alphabetical order, the order serde_json gives a `Value`'s keys,
// so the log's bytes are what they were.

/// A point of the scene [m], to the centimetre.
#[derive(Serialize, Clone, Copy)]
struct Point {
    x: f64,
    y: f64,
    z: f64,
}

fn point(x: f64, y: f64, z: f64) -> Point {
    Point {
        x: cm(x),
        y: cm(y),
        z: cm(z),
    }
}

#[derive(Serialize, Clone, Copy)]
struct Color {
    a: f64,
    b: f64,
    g: f64,
    r: f64,
}

fn color(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { a, b, g, r }
}

/// No rotation, with its keys in alphabetical order.
#[derive(Serialize)]
struct Unrotated {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

/// An unrotated pose at `position`.
#[derive(Serialize)]
struct Pose {
    orientation: Unrotated,
    position: Point,
}

fn pose_at(position: Point) -> Pose {
    Pose {
        orientation: Unrotated {
            w: 1.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        position,
    }
}

/// Foxglove's `time` with its keys in alphabetical order.
#[derive(Serialize)]
struct SortedStamp {
    nsec: u64,
    sec: u64,
}

impl SortedStamp {
    fn of(t_ns: i64) -> SortedStamp {
        let s = Stamp::of(t_ns);
        SortedStamp {
            nsec: s.nsec,
            sec: s.sec,
        }
    }
}

/// A `foxglove.LinePrimitive`: 0 line strip, 2 line list.
#[derive(Serialize)]
struct Line {
    color: Color,
    colors: [(); 0],
    indices: [(); 0],
    points: Vec<Point>,
    pose: Pose,
    scale_invariant: bool,
    thickness: f64,
    #[serde(rename = "type")]
    kind: u8,
}

fn line(kind: u8, pts: &[(f64, f64)], thickness_m: f64, c: Color) -> Line {
    Line {
        color: c,
        colors: [],
        indices: [],
        points: pts.iter().map(|&(x, y)| point(x, y, 0.0)).collect(),
        pose: pose_at(point(0.0, 0.0, 0.0)),
        scale_invariant: false,
        thickness: thickness_m,
        kind,
    }
}

/// A `foxglove.TextPrimitive`, a billboard.
#[derive(Serialize)]
struct Text {
    billboard: bool,
    color: Color,
    font_size: f64,
    pose: Pose,
    scale_invariant: bool,
    text: String,
}

fn text(x: f64, y: f64, z: f64, s: &str, c: Color) -> Text {
    Text {
        billboard: true,
        color: c,
        font_size: 14.0,
        pose: pose_at(point(x, y, z)),
        scale_invariant: true,
        text: s.to_string(),
    }
}

/// A `foxglove.CubePrimitive`.
#[derive(Serialize)]
struct Cube {
    color: Color,
    pose: Pose,
    size: Point,
}

/// A `foxglove.SceneEntity` with the given primitives.
#[derive(Serialize)]
struct Entity {
    arrows: [(); 0],
    cubes: Vec<Cube>,
    cylinders: [(); 0],
    frame_id: &'static str,
    frame_locked: bool,
    id: &'static str,
    lifetime: SortedStamp,
    lines: Vec<Line>,
    metadata: [(); 0],
    models: [(); 0],
    spheres: [(); 0],
    texts: Vec<Text>,
    timestamp: SortedStamp,
    triangles: [(); 0],
}

fn entity(
    t_ns: i64,
    frame: &'static str,
    id: &'static str,
    lines: Vec<Line>,
    cubes: Vec<Cube>,
    texts: Vec<Text>,
) -> Entity {
    Entity {
        arrows: [],
        cubes,
        cylinders: [],
        frame_id: frame,
        frame_locked: true,
        id,
        lifetime: SortedStamp::of(0),
        lines,
        metadata: [],
        models: [],
        spheres: [],
        texts,
        timestamp: SortedStamp::of(t_ns),
        triangles: [],
    }
}

/// A `foxglove.SceneUpdate` that deletes nothing.
#[derive(Serialize)]
struct SceneUpdate {
    deletions: [(); 0],
    entities: Vec<Entity>,
}

fn update(entities: Vec<Entity>) -> Vec<u8> {
    serde_json::to_vec(&SceneUpdate {
        deletions: [],
        entities,
    })
    .expect("json")
}

impl Scene {
    pub fn new(s: &ResolvedScenario) -> Scene {
        Scene {
            receiver_outline_m: outline_m(&HullForm::receiver(&s.hull)),
            supply_outline_m: outline_m(&HullForm::supply(&s.supply_hull)),
            station_long_ft: s.scenario.station.sep_long_ft,
            station_lat_ft: s.scenario.station.sep_lat_ft,
            lat_band_ft: s.scenario.criteria.lat_band_ft,
            long_band_ft: s.scenario.criteria.long_band_ft,
            supply_course_rad: s.scenario.supply.course_deg.to_radians(),
            next_ships_ns: 0,
            next_separation_ns: 0,
            next_tf_ns: 0,
        }
    }

    /// The supply ship in `world` and the receiving ship in `supply` at
    /// simulated time `t_s`, the receiver in state `st`.
    pub fn poses(&self, s: &ResolvedScenario, t_s: f64, st: &ShipState) -> (Pose2, Pose2) {
        let (sn, se) = geometry::supply_position_ft(s, t_s);
        let supply = Pose2 {
            x_m: se * M_PER_FT,
            y_m: sn * M_PER_FT,
            yaw_rad: std::f64::consts::FRAC_PI_2 - self.supply_course_rad,
        };
        let (long_ft, lat_ft) = geometry::separation_ft(s, t_s, st.x_north_ft, st.y_east_ft);
        let receiver = Pose2 {
            x_m: long_ft * M_PER_FT,
            y_m: -lat_ft * M_PER_FT,
            yaw_rad: -(st.heading_rad - self.supply_course_rad),
        };
        (supply, receiver)
    }

    /// Whether the transforms are due at `t_ns` (every [`TF_EVERY_NS`]).
    pub fn tf_due(&mut self, t_ns: i64) -> bool {
        if t_ns < self.next_tf_ns {
            return false;
        }
        self.next_tf_ns = (t_ns / TF_EVERY_NS + 1) * TF_EVERY_NS;
        true
    }

    /// Both `foxglove.FrameTransform`s (world -> supply, supply -> receiver).
    pub fn transforms_json(&self, t_ns: i64, supply: Pose2, receiver: Pose2) -> [Vec<u8>; 2] {
        let tf = |parent: &'static str, child: &'static str, p: Pose2| {
            let m = FrameTransform {
                timestamp: Stamp::of(t_ns),
                parent_frame_id: parent,
                child_frame_id: child,
                translation: Vec3 {
                    x: p.x_m,
                    y: p.y_m,
                    z: 0.0,
                },
                rotation: Quat::z(p.yaw_rad),
            };
            serde_json::to_vec(&m).expect("json")
        };
        [tf(WORLD, SUPPLY, supply), tf(SUPPLY, RECEIVER, receiver)]
    }

    /// The hulls and the station marker, if one is due at `t_ns`.
    pub fn ships_json(&mut self, t_ns: i64) -> Option<Vec<u8>> {
        if t_ns < self.next_ships_ns {
            return None;
        }
        self.next_ships_ns = (t_ns / SHIPS_EVERY_NS + 1) * SHIPS_EVERY_NS;
        let grey = color(0.65, 0.67, 0.70, 1.0);
        let blue = color(0.20, 0.55, 1.00, 1.0);
        let green = color(0.20, 0.85, 0.35, 0.6);
        let (sx, sy) = (
            self.station_long_ft * M_PER_FT,
            -self.station_lat_ft * M_PER_FT,
        );
        let station_cube = Cube {
            color: green,
            pose: pose_at(point(sx, sy, 0.0)),
            size: point(4.0, 4.0, 0.5),
        };
        let label = format!("station {:.0} ft", self.station_lat_ft);
        let entities = vec![
            entity(
                t_ns,
                SUPPLY,
                "supply-hull",
                vec![line(0, &self.supply_outline_m, 0.6, grey)],
                vec![],
                vec![text(0.0, 0.0, 8.0, "supply", grey)],
            ),
            entity(
                t_ns,
                RECEIVER,
                "receiver-hull",
                vec![line(0, &self.receiver_outline_m, 0.6, blue)],
                vec![],
                vec![text(0.0, 0.0, 8.0, "receiver", blue)],
            ),
            entity(
                t_ns,
                SUPPLY,
                "station",
                vec![],
                vec![station_cube],
                vec![text(sx, sy, 3.0, &label, green)],
            ),
        ];
        Some(update(entities))
    }

    /// The station and the band of the scenario's `[criteria]` around it
    /// (`unrep.Station`), for plots next to the separations; sent with the hulls.
    pub fn station_json(&self) -> Vec<u8> {
        let (lat, long) = (self.station_lat_ft, self.station_long_ft);
        let (bl, bg) = (self.lat_band_ft, self.long_band_ft);
        serde_json::to_vec(&json!({
            "sep_lat_ft": lat, "lat_low_ft": lat - bl, "lat_high_ft": lat + bl,
            "sep_long_ft": long, "long_low_ft": long - bg, "long_high_ft": long + bg,
        }))
        .expect("json")
    }

    /// The separation lines (longitudinal along the supply ship's course,
    /// then lateral to the receiver's midships), if due at `t_ns`.
    pub fn separation_json(&mut self, t_ns: i64, receiver: Pose2) -> Option<Vec<u8>> {
        if t_ns < self.next_separation_ns {
            return None;
        }
        self.next_separation_ns = (t_ns / SEPARATION_EVERY_NS + 1) * SEPARATION_EVERY_NS;
        let orange = color(1.0, 0.6, 0.1, 1.0);
        let (x, y) = (receiver.x_m, receiver.y_m);
        let pts = [(0.0, 0.0), (x, 0.0), (x, 0.0), (x, y)];
        let label = format!("long {:.0} ft, lat {:.1} ft", x / M_PER_FT, -y / M_PER_FT);
        let e = entity(
            t_ns,
            SUPPLY,
            "separation",
            vec![line(2, &pts, 0.3, orange)],
            vec![],
            vec![text(x, 0.5 * y, 4.0, &label, orange)],
        );
        Some(update(vec![e]))
    }
}

/// JSON schema of the `foxglove.SceneUpdate` messages this log carries (the
/// fields it uses; Foxglove reads the type by name).
pub const SCENE_UPDATE_SCHEMA: &str = r##"{"title":"foxglove.SceneUpdate","type":"object","$defs":{"time":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"vec3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"required":["x","y","z"]},"quat":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}},"required":["x","y","z","w"]},"pose":{"type":"object","properties":{"position":{"$ref":"#/$defs/vec3"},"orientation":{"$ref":"#/$defs/quat"}}},"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}},"properties":{"deletions":{"type":"array","items":{"type":"object"}},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":{"$ref":"#/$defs/time"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"lines":{"type":"array","items":{"type":"object","properties":{"type":{"type":"integer","description":"0 line strip, 1 line loop, 2 line list"},"pose":{"$ref":"#/$defs/pose"},"thickness":{"type":"number","description":"[m]"},"points":{"type":"array","items":{"$ref":"#/$defs/vec3"}},"color":{"$ref":"#/$defs/color"}}}},"cubes":{"type":"array","items":{"type":"object","properties":{"pose":{"$ref":"#/$defs/pose"},"size":{"$ref":"#/$defs/vec3"},"color":{"$ref":"#/$defs/color"}}}},"texts":{"type":"array","items":{"type":"object","properties":{"pose":{"$ref":"#/$defs/pose"},"text":{"type":"string"}}}}}}}},"required":["deletions","entities"]}"##;

/// JSON schema of `unrep.Station`.
pub const STATION_SCHEMA: &str = r#"{"title":"unrep.Station","description":"The station and the band of the scenario's [criteria] around it","type":"object","properties":{"sep_lat_ft":{"type":"number","description":"station lateral separation, + to starboard [ft]"},"lat_low_ft":{"type":"number"},"lat_high_ft":{"type":"number"},"sep_long_ft":{"type":"number","description":"station longitudinal separation, + ahead [ft]"},"long_low_ft":{"type":"number"},"long_high_ft":{"type":"number"}},"required":["sep_lat_ft","lat_low_ft","lat_high_ft","sep_long_ft","long_low_ft","long_high_ft"]}"#;

/// JSON schema of `foxglove.FrameTransform`.
pub const FRAME_TRANSFORM_SCHEMA: &str = r#"{"title":"foxglove.FrameTransform","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"required":["x","y","z"],"description":"[m]"},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}},"required":["x","y","z","w"]}},"required":["timestamp","parent_frame_id","child_frame_id","translation","rotation"]}"#;

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> ResolvedScenario {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-calm.toml");
        unrep_msgs::config::load_scenario(&path, None, None).unwrap()
    }

    /// Rotates (x, y) by `yaw` and adds the translation: a child-frame point in the parent.
    fn apply(p: Pose2, (x, y): (f64, f64)) -> (f64, f64) {
        let (s, c) = p.yaw_rad.sin_cos();
        (p.x_m + c * x - s * y, p.y_m + s * x + c * y)
    }

    #[test]
    fn the_receivers_bow_lands_where_the_simulation_puts_it() {
        // A supply ship steaming 060 deg, the receiver 40 ft ahead and 130 ft
        // to starboard of it, heading 065 deg (5 deg to starboard of the course).
        let mut s = scenario();
        s.scenario.supply.course_deg = 60.0;
        let scene = Scene::new(&s);
        let t_s = 12.0;
        let (sn, se) = geometry::supply_position_ft(&s, t_s);
        let c = 60f64.to_radians();
        // Ahead and starboard unit vectors of the course, in (north, east).
        let (ahead, stbd) = ((c.cos(), c.sin()), (-c.sin(), c.cos()));
        let (long, lat) = (40.0, 130.0);
        let st = ShipState {
            x_north_ft: sn + long * ahead.0 + lat * stbd.0,
            y_east_ft: se + long * ahead.1 + lat * stbd.1,
            heading_rad: 65f64.to_radians(),
            ..Default::default()
        };
        let (sup, rec) = scene.poses(&s, t_s, &st);
        // A point 100 ft forward of the receiver's midships, by hand in (north, east):
        let h = 65f64.to_radians();
        let bow_n = st.x_north_ft + 100.0 * h.cos();
        let bow_e = st.y_east_ft + 100.0 * h.sin();
        // ... and through both transforms, in world ENU metres.
        let in_supply = apply(rec, (100.0 * M_PER_FT, 0.0));
        let (e, n) = apply(sup, in_supply);
        assert!(
            (e - bow_e * M_PER_FT).abs() < 1e-9,
            "east {e} vs {}",
            bow_e * M_PER_FT
        );
        assert!(
            (n - bow_n * M_PER_FT).abs() < 1e-9,
            "north {n} vs {}",
            bow_n * M_PER_FT
        );
        // Starboard is -y in the supply frame.
        assert!((rec.y_m + lat * M_PER_FT).abs() < 1e-9);
    }

    #[test]
    fn scene_updates_come_at_their_own_rates() {
        let s = scenario();
        let mut scene = Scene::new(&s);
        let p = Pose2 {
            x_m: 1.0,
            y_m: -40.0,
            yaw_rad: 0.0,
        };
        let ships = (0..=40)
            .filter(|k| scene.ships_json(k * 50_000_000).is_some())
            .count();
        let seps = (0..=40)
            .filter(|k| scene.separation_json(k * 50_000_000, p).is_some())
            .count();
        let tfs = (0..=40).filter(|k| scene.tf_due(k * 50_000_000)).count();
        // 0 to 2 s at 20 Hz: hulls at 0 and 2 s; separation every 0.5 s; transforms at 10 Hz.
        assert_eq!((ships, seps, tfs), (2, 5, 21));
    }
}
