//! The 3D scene of a run, for Foxglove's 3D panel with no internet:
//! `foxglove.FrameTransform`s world -> control ship -> every other ship
//! (each frame named after its ship: `supply`, `receiver` in a two-ship
//! run), and `foxglove.SceneUpdate`s with every hull's waterline outline,
//! each station's marker and each ship's separation lines.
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
use unrep_msgs::{ResolvedScenario, ShipState};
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

/// The world frame's name (a ship's frame is named after the ship).
pub const WORLD: &str = "world";

/// A ship as the scene draws it.
struct Drawn {
    /// Its frame (its name), and its entities' ids: `<name>-hull`, and
    /// `station`, `separation` after its key (bare for the empty key).
    frame: &'static str,
    key: &'static str,
    hull_id: &'static str,
    station_id: &'static str,
    separation_id: &'static str,
    outline_m: Vec<(f64, f64)>,
    color: Color,
    /// (longitudinal, lateral) [ft] from the control ship, for the ships
    /// that have one.
    station_ft: Option<(f64, f64)>,
    /// Its station's label: `station 130 ft`, with the ship's name in a group.
    station_label: String,
    /// A lifeguard: its station's distance astern on the control ship's
    /// track [ft], and the track as the recorder has seen it (the station
    /// is drawn there, in `world`, not in the control ship's frame).
    on_track: Option<(f64, Option<unrep_msgs::geometry::Trail>)>,
}

/// What the scene draws, fixed for a run, and when it draws it next.
pub struct Scene {
    ships: Vec<Drawn>,
    control: usize,
    /// The course the control ship came on before the run [rad].
    base_course_rad: f64,
    lat_band_ft: f64,
    long_band_ft: f64,
    next_ships_ns: i64,
    next_separation_ns: i64,
    next_tf_ns: i64,
}

/// The colours of the ships that are not the control ship, in order.
const PALETTE: [(f64, f64, f64); 4] = [
    (0.20, 0.55, 1.00),
    (0.85, 0.25, 0.25),
    (0.60, 0.35, 0.85),
    (0.95, 0.75, 0.15),
];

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

/// `<kind>` for the empty key, `<key>-<kind>` for another.
fn keyed(key: &str, kind: &str) -> &'static str {
    if key.is_empty() {
        crate::intern(kind)
    } else {
        crate::intern(&format!("{key}-{kind}"))
    }
}

impl Scene {
    pub fn new(s: &ResolvedScenario) -> Scene {
        let control = s.control_index();
        let mut others = 0;
        let ships = s
            .ships
            .iter()
            .enumerate()
            .map(|(i, ship)| {
                let (r, g, b) = if i == control {
                    (0.65, 0.67, 0.70)
                } else {
                    others += 1;
                    PALETTE[(others - 1) % PALETTE.len()]
                };
                let form = if i == control {
                    HullForm::supply(&ship.outline)
                } else {
                    HullForm::receiver(ship.plant_hull())
                };
                let station = ship
                    .spec
                    .station
                    .as_ref()
                    .map(|st| (st.sep_long_ft, st.sep_lat_ft));
                let name = crate::intern(ship.name());
                let label = match (ship.key.is_empty(), station) {
                    (_, None) => String::new(),
                    (true, Some((_, lat))) => format!("station {lat:.0} ft"),
                    (false, Some((_, lat))) => format!("{name} station {lat:.0} ft"),
                };
                Drawn {
                    frame: name,
                    key: crate::intern(&ship.key),
                    hull_id: crate::intern(&format!("{name}-hull")),
                    station_id: keyed(&ship.key, "station"),
                    separation_id: keyed(&ship.key, "separation"),
                    outline_m: outline_m(&form),
                    color: color(r, g, b, 1.0),
                    station_ft: station,
                    station_label: label,
                    on_track: s.astern_on_track_ft(i).map(|d| (d, None)),
                }
            })
            .collect();
        Scene {
            ships,
            control,
            base_course_rad: s.scenario.supply.course_deg.to_radians(),
            lat_band_ft: s.scenario.criteria.lat_band_ft,
            long_band_ft: s.scenario.criteria.long_band_ft,
            next_ships_ns: 0,
            next_separation_ns: 0,
            next_tf_ns: 0,
        }
    }

    /// Every ship's pose at these states (in the run's order): the control
    /// ship's in `world` (east-north-up at the map's origin), every other
    /// ship's in the control ship's frame.
    pub fn poses(&self, states: &[ShipState]) -> Vec<Pose2> {
        let c = &states[self.control];
        states
            .iter()
            .enumerate()
            .map(|(i, st)| {
                if i == self.control {
                    return Pose2 {
                        x_m: c.y_east_ft * M_PER_FT,
                        y_m: c.x_north_ft * M_PER_FT,
                        yaw_rad: std::f64::consts::FRAC_PI_2 - c.heading_rad,
                    };
                }
                let (dn, de) = (st.x_north_ft - c.x_north_ft, st.y_east_ft - c.y_east_ft);
                let (sh, ch) = c.heading_rad.sin_cos();
                let (long_ft, lat_ft) = (dn * ch + de * sh, -dn * sh + de * ch);
                Pose2 {
                    x_m: long_ft * M_PER_FT,
                    y_m: -lat_ft * M_PER_FT,
                    yaw_rad: -(st.heading_rad - c.heading_rad),
                }
            })
            .collect()
    }

    /// Every message of the scene due at `t_ns`, with every ship's state
    /// (in the run's order): the transforms (10 Hz), the hulls and the
    /// stations (every 2 s), the separation lines (2 Hz).
    pub fn at(&mut self, t_ns: i64, states: &[ShipState]) -> Vec<(crate::Topic, Vec<u8>)> {
        let c = &states[self.control];
        for d in &mut self.ships {
            if let Some((astern_ft, trail)) = &mut d.on_track {
                trail
                    .get_or_insert_with(|| {
                        unrep_msgs::geometry::Trail::new(
                            c.x_north_ft,
                            c.y_east_ft,
                            self.base_course_rad,
                            *astern_ft,
                        )
                    })
                    .push(c.x_north_ft, c.y_east_ft);
            }
        }
        let poses = self.poses(states);
        let mut out = vec![];
        if self.tf_due(t_ns) {
            out.extend(
                self.transforms_json(t_ns, &poses)
                    .into_iter()
                    .map(|j| (crate::Topic::Transforms, j)),
            );
        }
        if let Some(j) = self.ships_json(t_ns) {
            out.push((crate::Topic::SceneShips, j));
            out.extend(self.stations_json());
        }
        if let Some(j) = self.separation_json(t_ns, &poses) {
            out.push((crate::Topic::SceneSeparation, j));
        }
        out
    }

    /// Whether the transforms are due at `t_ns` (every [`TF_EVERY_NS`]).
    pub fn tf_due(&mut self, t_ns: i64) -> bool {
        if t_ns < self.next_tf_ns {
            return false;
        }
        self.next_tf_ns = (t_ns / TF_EVERY_NS + 1) * TF_EVERY_NS;
        true
    }

    /// Every ship's `foxglove.FrameTransform`: world -> control ship, then
    /// control ship -> each other ship, in the run's order.
    pub fn transforms_json(&self, t_ns: i64, poses: &[Pose2]) -> Vec<Vec<u8>> {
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
        let c = self.ships[self.control].frame;
        let mut v = vec![tf(WORLD, c, poses[self.control])];
        for (i, d) in self.ships.iter().enumerate() {
            if i != self.control {
                v.push(tf(c, d.frame, poses[i]));
            }
        }
        v
    }

    /// Every hull and station marker, if due at `t_ns`.
    pub fn ships_json(&mut self, t_ns: i64) -> Option<Vec<u8>> {
        if t_ns < self.next_ships_ns {
            return None;
        }
        self.next_ships_ns = (t_ns / SHIPS_EVERY_NS + 1) * SHIPS_EVERY_NS;
        let green = color(0.20, 0.85, 0.35, 0.6);
        let control = self.ships[self.control].frame;
        let mut entities: Vec<Entity> = self
            .ships
            .iter()
            .map(|d| {
                entity(
                    t_ns,
                    d.frame,
                    d.hull_id,
                    vec![line(0, &d.outline_m, 0.6, d.color)],
                    vec![],
                    vec![text(0.0, 0.0, 8.0, d.frame, d.color)],
                )
            })
            .collect();
        for d in &self.ships {
            let Some((long, lat)) = d.station_ft else {
                continue;
            };
            // A lifeguard's station is the point of the track astern (in
            // world: x east, y north); any other's is in the control ship's frame.
            let (frame, sx, sy) = match &d.on_track {
                Some((astern_ft, Some(trail))) => {
                    let (n, e) = trail.point(*astern_ft);
                    (WORLD, e * M_PER_FT, n * M_PER_FT)
                }
                _ => (control, long * M_PER_FT, -lat * M_PER_FT),
            };
            let cube = Cube {
                color: green,
                pose: pose_at(point(sx, sy, 0.0)),
                size: point(4.0, 4.0, 0.5),
            };
            entities.push(entity(
                t_ns,
                frame,
                d.station_id,
                vec![],
                vec![cube],
                vec![text(sx, sy, 3.0, &d.station_label, green)],
            ));
        }
        Some(update(entities))
    }

    /// Each station and the band of the scenario's `[criteria]` around it
    /// (`unrep.Station`), on its ship's channel, for plots next to the
    /// separations; sent with the hulls.
    pub fn stations_json(&self) -> Vec<(crate::Topic, Vec<u8>)> {
        let (bl, bg) = (self.lat_band_ft, self.long_band_ft);
        self.ships
            .iter()
            .filter_map(|d| {
                let (long, lat) = d.station_ft?;
                let j = serde_json::to_vec(&json!({
                    "sep_lat_ft": lat, "lat_low_ft": lat - bl, "lat_high_ft": lat + bl,
                    "sep_long_ft": long, "long_low_ft": long - bg, "long_high_ft": long + bg,
                }))
                .expect("json");
                Some((crate::Topic::Station(d.key), j))
            })
            .collect()
    }

    /// Each ship's separation lines from the control ship (longitudinal
    /// along its heading, then lateral to the ship's midships), if due at
    /// `t_ns`.
    pub fn separation_json(&mut self, t_ns: i64, poses: &[Pose2]) -> Option<Vec<u8>> {
        if t_ns < self.next_separation_ns {
            return None;
        }
        self.next_separation_ns = (t_ns / SEPARATION_EVERY_NS + 1) * SEPARATION_EVERY_NS;
        let orange = color(1.0, 0.6, 0.1, 1.0);
        let control = self.ships[self.control].frame;
        let entities = self
            .ships
            .iter()
            .zip(poses)
            .enumerate()
            .filter(|(i, _)| *i != self.control)
            .map(|(_, (d, p))| {
                let (x, y) = (p.x_m, p.y_m);
                let pts = [(0.0, 0.0), (x, 0.0), (x, 0.0), (x, y)];
                let label = format!("long {:.0} ft, lat {:.1} ft", x / M_PER_FT, -y / M_PER_FT);
                entity(
                    t_ns,
                    control,
                    d.separation_id,
                    vec![line(2, &pts, 0.3, orange)],
                    vec![],
                    vec![text(x, 0.5 * y, 4.0, &label, orange)],
                )
            })
            .collect();
        Some(update(entities))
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
    use unrep_msgs::geometry;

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
        let track = geometry::Track::of(&s);
        let supply = track.state(unrep_msgs::SimTime {
            step: 240,
            t_ns: 12_000_000_000,
        });
        let (sn, se) = (supply.x_north_ft, supply.y_east_ft);
        assert_eq!((sn, se), geometry::supply_position_ft(&s, t_s));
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
        let poses = scene.poses(&[supply, st]);
        let (sup, rec) = (poses[0], poses[1]);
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
        let states = [ShipState::default(); 2];
        let mut n = std::collections::BTreeMap::new();
        for k in 0..=40 {
            for (t, _) in scene.at(k * 50_000_000, &states) {
                *n.entry(t.name()).or_insert(0) += 1;
            }
        }
        // 0 to 2 s at 20 Hz: hulls and station at 0 and 2 s; separation
        // every 0.5 s; transforms (two each) at 10 Hz.
        assert_eq!(n["/scene/ships"], 2);
        assert_eq!(n["/station"], 2);
        assert_eq!(n["/scene/separation"], 5);
        assert_eq!(n["/tf"], 2 * 21);
    }

    #[test]
    fn a_group_draws_every_hull_and_station_in_the_control_ships_frame() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-group.toml");
        let s = unrep_msgs::config::load_scenario(&path, None, None).unwrap();
        let mut scene = Scene::new(&s);
        let states = [ShipState::default(); 4];
        let msgs = scene.at(0, &states);
        let tfs: Vec<serde_json::Value> = msgs
            .iter()
            .filter(|(t, _)| *t == crate::Topic::Transforms)
            .map(|(_, j)| serde_json::from_slice(j).unwrap())
            .collect();
        let pairs: Vec<(String, String)> = tfs
            .iter()
            .map(|t| {
                let f = |k: &str| t[k].as_str().unwrap().to_string();
                (f("parent_frame_id"), f("child_frame_id"))
            })
            .collect();
        let want = [
            ("world", "oiler"),
            ("oiler", "starboard"),
            ("oiler", "port"),
            ("oiler", "lifeguard"),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()));
        assert_eq!(pairs, want);
        let ships: serde_json::Value = serde_json::from_slice(
            &msgs
                .iter()
                .find(|(t, _)| *t == crate::Topic::SceneShips)
                .unwrap()
                .1,
        )
        .unwrap();
        let ids: Vec<&str> = ships["entities"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["id"].as_str().unwrap())
            .collect();
        assert_eq!(
            ids,
            [
                "oiler-hull",
                "starboard-hull",
                "port-hull",
                "lifeguard-hull",
                "starboard-station",
                "port-station",
                "lifeguard-station"
            ]
        );
        let stations: Vec<&str> = msgs
            .iter()
            .filter_map(|(t, _)| matches!(t, crate::Topic::Station(_)).then(|| t.name()))
            .collect();
        assert_eq!(
            stations,
            ["/starboard/station", "/port/station", "/lifeguard/station"]
        );
    }

    /// The lifeguard's station marker is the point 3000 ft astern on the
    /// oiler's track, in `world`: the oiler sails 4000 ft north, then turns
    /// east and sails 2000 ft; the point 3000 ft back along that track is
    /// 1000 ft south of the corner (worked out by hand), whatever the
    /// oiler's heading now (east).
    #[test]
    fn the_lifeguards_station_is_drawn_on_the_oilers_track_astern() {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios/unrep-group.toml");
        let s = unrep_msgs::config::load_scenario(&path, None, None).unwrap();
        let mut scene = Scene::new(&s);
        let mut states = [ShipState::default(); 4];
        let mut last = vec![];
        let track = (0..=400)
            .map(|k| (10.0 * k as f64, 0.0, 0.0))
            .chain((1..=200).map(|k| (4000.0, 10.0 * k as f64, 90f64.to_radians())));
        for (k, (n, e, h)) in track.enumerate() {
            states[0].x_north_ft = n;
            states[0].y_east_ft = e;
            states[0].heading_rad = h;
            last = scene.at(k as i64 * SHIPS_EVERY_NS, &states);
        }
        let ships: serde_json::Value = serde_json::from_slice(
            &last
                .iter()
                .find(|(t, _)| *t == crate::Topic::SceneShips)
                .unwrap()
                .1,
        )
        .unwrap();
        let entity = |id: &str| {
            ships["entities"]
                .as_array()
                .unwrap()
                .iter()
                .find(|e| e["id"] == id)
                .unwrap()
                .clone()
        };
        let lg = entity("lifeguard-station");
        assert_eq!(lg["frame_id"], "world");
        let p = &lg["cubes"][0]["pose"]["position"];
        let (x_m, y_m) = (p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap());
        assert!(x_m.abs() < 1e-6, "east {x_m} m");
        assert!((y_m - 3000.0 * M_PER_FT).abs() < 1e-6, "north {y_m} m");
        // A receiver's station stays in the oiler's frame.
        assert_eq!(entity("starboard-station")["frame_id"], "oiler");
    }
}
