//! The bridge's logic, without its sockets: which sentences are due at a
//! step and what they say, what a device's line means, who holds the helm,
//! and the counts summary.json reports. The transport around it
//! (`unrep_orchestra::nmea_host`) feeds it the run's outputs and the
//! devices' lines, and sends what it returns.

use crate::ais::{self, Position, Static};
use crate::command::{order_of, Order};
use crate::device::{silent, Held};
use crate::frame::{frame, parse, Reject};
use crate::sentences::{encode, htd, OwnShip, Steering, Talkers};
use serde::Serialize;
use std::collections::BTreeMap;
use unrep_msgs::config::{Nmea, FPS_PER_KN, NMEA_SENTENCES};
use unrep_msgs::geo::{Geo, M_PER_FT};
use unrep_msgs::{geometry, Command, ResolvedScenario, ShipState};

/// Rejected lines kept with their text per kind, for the summary.
pub const EXAMPLES_PER_KIND: usize = 5;

/// A client of the bridge, as the transport names it.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Client {
    /// `tcp://IP:PORT`, `udp://IP:PORT`, `serial:PATH`, `device:...`.
    pub name: String,
    /// Its IP address, if it has one.
    pub ip: Option<std::net::IpAddr>,
    /// It came in through the command channel of its own (`command_from` other than `server`).
    pub command_channel: bool,
}

/// An event of the bridge (summary.json `nmea.events`, the `/nmea/events` channel).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BridgeEvent {
    pub event: String,
    pub t_s: f64,
    pub detail: String,
}

/// What the bridge counted (summary.json `nmea`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Sentences sent, by formatter (VDM counts fragments).
    pub sent: BTreeMap<String, u64>,
    /// Lines received, every kind.
    pub received: u64,
    /// Commands applied, by formatter.
    pub applied: BTreeMap<String, u64>,
    /// Well-formed sentences that are not commands, ignored.
    pub ignored: u64,
    /// Lines not applied, by reason (`frame::Reject`).
    pub rejected: BTreeMap<String, u64>,
    /// A few rejected lines of each reason, with why.
    pub rejected_examples: BTreeMap<String, Vec<String>>,
    /// Sentences a slow client lost (its oldest first).
    pub dropped_for_slow_clients: u64,
    /// Sentences replaced, unsent, by a newer one of their kind in a slow
    /// client's queue or on a serial line slower than the rate set (newest
    /// wins: nothing waits longer than its period), by kind.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub stale: BTreeMap<String, u64>,
    pub clients_connected: u64,
    pub clients_refused: u64,
    pub events: Vec<BridgeEvent>,
}

impl Stats {
    pub fn reject(&mut self, why: Reject, line: &[u8], detail: &str) {
        *self.rejected.entry(why.name().into()).or_default() += 1;
        let ex = self.rejected_examples.entry(why.name().into()).or_default();
        if ex.len() < EXAMPLES_PER_KIND {
            let text: String = String::from_utf8_lossy(&line[..line.len().min(100)])
                .chars()
                .map(|c| if c.is_control() { '.' } else { c })
                .collect();
            ex.push(format!("{}: {detail}", text.trim_end_matches('.')));
        }
    }
}

/// What became of a device's line.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// A command applied; the orders in force are now these.
    Applied(Held),
    Ignored,
    Rejected(Reject, String),
}

/// A hull file's name as an AIS ship name: up to its first `(` or `,`,
/// in capitals, AIS characters only, at most 20 ("T-AO-187 (Henry J.
/// Kaiser class), generic lines" is "T-AO-187").
pub fn ais_name(hull_name: &str) -> String {
    let head = hull_name.split(['(', ',']).next().unwrap_or("").trim();
    head.to_ascii_uppercase()
        .chars()
        .filter(|c| (' '..'`').contains(c))
        .take(20)
        .collect()
}

/// The bridge of a run.
pub struct Bridge {
    s: ResolvedScenario,
    n: Nmea,
    geo: Geo,
    talkers: Talkers,
    /// (sentence, period in base steps; 0 = off).
    schedule: Vec<(&'static str, u64)>,
    /// The run is steered by the device.
    steering: bool,
    command: Option<Command>,
    held: Held,
    /// The client holding the helm.
    helm: Option<Client>,
    ais_every_steps: u64,
    static_every_steps: u64,
    silent_reported: bool,
    /// The steering alarm, while the helm is lost ([`Alarm`]).
    alarm: Option<Alarm>,
    pub stats: Stats,
    /// Every other ship of the run as an AIS target: from its plant's
    /// states ([`Bridge::on_target`]), or from its track with the own
    /// ship's states for a ship held on one.
    targets: Vec<Target>,
}

/// The steering alarm (IEC 61162-1 ALR): raised when the device holding
/// the helm disconnects or falls silent, sent to every client at once, on
/// each change and every [`ALARM_REPEAT_S`] while it stands; acknowledged
/// by any client's ACK of its number; normal again (and sent so) when a
/// device commands again.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Alarm {
    /// Simulated time its condition last changed [ns].
    since_t_ns: i64,
    /// A, threshold exceeded (standing), or V (back to normal).
    condition: char,
    acknowledged: bool,
    /// To be sent at the next step (a change), else at this step.
    due_step: u64,
}

/// The steering alarm's number in ALR and ACK.
pub const STEERING_ALARM: u32 = 1;
/// How often a standing alarm is sent again [s of simulated time].
pub const ALARM_REPEAT_S: f64 = 30.0;

/// ALR (IEC 61162-1): time of the last change, alarm number, condition,
/// acknowledgement state, text.
pub fn alr(utc: &str, condition: char, acknowledged: bool, talker: &str) -> String {
    frame(
        '$',
        &format!(
            "{talker}ALR,{utc},{STEERING_ALARM:03},{condition},{},STEERING COMMAND LOST",
            if acknowledged { 'A' } else { 'V' }
        ),
    )
}

/// The supply ship's AIS static data (`[nmea]`'s identity), for a hull
/// of particulars `h` named `name`.
fn supply_static(n: &Nmea, h: &unrep_msgs::config::SupplyPrincipal, name: String) -> Static {
    let half = |ft: f64| (ft * M_PER_FT / 2.0).round();
    Static {
        mmsi: n.supply_mmsi,
        imo: n.supply_imo,
        call_sign: n.supply_call_sign.clone(),
        name,
        ship_type: n.supply_ship_type,
        to_bow_m: half(h.length_ft) as u16,
        to_stern_m: half(h.length_ft) as u16,
        to_port_m: half(h.beam_ft) as u8,
        to_starboard_m: half(h.beam_ft) as u8,
        epfd: 1,
        eta: None,
        draught_m: h.draft_ft * M_PER_FT,
        destination: n.supply_destination.clone(),
    }
}

/// A ship as an AIS target: its static data and their sequence number.
struct Target {
    /// Its index in the run's ships.
    ship: usize,
    ais_static: Static,
    static_seq: u8,
    /// Held on its track: it reports with the own ship's states.
    on_track: bool,
}

impl Target {
    fn new(ship: usize, ais_static: Static, on_track: bool) -> Target {
        Target {
            ship,
            ais_static,
            static_seq: 0,
            on_track,
        }
    }

    /// Its static data (type 5, two fragments), the sequence number moved on.
    fn static_report(&mut self) -> [String; 2] {
        let seq = self.static_seq;
        self.static_seq = (seq + 1) % 10;
        ais::static_report(&self.ais_static, "AI", seq, 'A')
    }

    /// A position report (type 1) of a ship under way replenishing: at
    /// `lat_lon_deg`, `sog_kn` over ground on `cog_deg`, heading
    /// `heading_deg`, turning at `rot_deg_min`, at `utc`.
    fn position_report(
        &self,
        lat_lon_deg: (f64, f64),
        (sog_kn, cog_deg): (f64, f64),
        heading_deg: f64,
        rot_deg_min: f64,
        utc: &chrono::DateTime<chrono::Utc>,
    ) -> String {
        ais::position_report(
            &Position {
                mmsi: self.ais_static.mmsi,
                status: 3, // restricted manoeuvrability: replenishment under way (COLREG 3(g))
                rot_deg_min: Some(rot_deg_min),
                sog_kn: Some(sog_kn),
                high_accuracy: true,
                lat_lon_deg: Some(lat_lon_deg),
                cog_deg: Some(cog_deg),
                heading_deg: Some(heading_deg.rem_euclid(360.0).round() as u16 % 360),
                second: Some(chrono::Timelike::second(utc) as u8),
            },
            "AI",
        )
    }
}

impl Bridge {
    /// The run's first bridge ([`ResolvedScenario::bridges`]; `[nmea] ship`,
    /// the two-ship form's receiving ship or a group's first receiver by
    /// default): its own sentences from its view of the run, every other
    /// ship an AIS target.
    /// The control ship has `[nmea]`'s identity (`supply_mmsi`, call sign,
    /// IMO number, destination); ship i of a group `supply_mmsi + i + 1`,
    /// named after the ship (the two-ship form's supply ship after its hull).
    pub fn new(s: &ResolvedScenario) -> Bridge {
        let (own, n) = s
            .bridges()
            .into_iter()
            .next()
            .expect("validated: a run with [nmea] has a ship it speaks for");
        Bridge::for_ship(s, own, n)
    }

    /// The characters a second this bridge sends (every sentence of its
    /// rate set, with CR LF, and the AIS of the targets on a track): what
    /// 60 s of its schedule writes for the ship at its start, over 60.
    pub fn chars_per_s(s: &ResolvedScenario, own: usize, n: Nmea) -> f64 {
        let mut b = Bridge::for_ship(s, own, n);
        b.steering = s.ships[own].controller == "nmea";
        let mut st = unrep_msgs::geometry::initial_ship_state(&s.ship_view(own));
        let steps = s.clock().steps_in(60.0);
        let mut chars = 0usize;
        for k in 0..steps {
            st.time = s.clock().at(k);
            chars += b.on_plant(&st).iter().map(String::len).sum::<usize>();
        }
        chars as f64 / 60.0
    }

    /// The bridge of ship `own`, its table `n` (a ship's own, or `[nmea]`).
    pub fn for_ship(s: &ResolvedScenario, own: usize, n: Nmea) -> Bridge {
        let view = s.ship_view(own);
        let clock = s.clock();
        let steps_of = |period_s: f64| clock.steps_in(period_s).max(1);
        let schedule = NMEA_SENTENCES
            .iter()
            .map(|(k, default)| {
                let hz = n.rates_hz.get(*k).copied().unwrap_or(*default);
                (*k, if hz > 0.0 { steps_of(1.0 / hz) } else { 0 })
            })
            .collect();
        let control = s.control_index();
        let targets = s
            .ships
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != own)
            .map(|(j, ship)| {
                let name = match s.form {
                    unrep_msgs::config::Form::TwoShip => ais_name(&ship.outline.name),
                    unrep_msgs::config::Form::Group => ais_name(ship.name()),
                };
                let mut st = supply_static(&n, &ship.outline.principal, name);
                if j != control {
                    st.mmsi = n.supply_mmsi + j as u32 + 1;
                    st.imo = 0;
                    st.call_sign = String::new();
                }
                Target::new(j, st, ship.kinematic)
            })
            .collect();
        Bridge {
            ais_every_steps: steps_of(ais::reporting_interval_s(s.scenario.supply.speed_kn)),
            static_every_steps: steps_of(ais::STATIC_INTERVAL_S),
            geo: Geo::of(s),
            talkers: Talkers::of(&n),
            schedule,
            steering: view.scenario.controller == "nmea",
            command: None,
            held: Held::default(),
            helm: None,
            silent_reported: false,
            alarm: None,
            stats: Stats::default(),
            targets,
            n,
            s: view,
        }
    }

    /// The AIS reports of ship `ship` due at its plant state `st`: a
    /// position report (type 1) at M.1371's interval for the replenishment
    /// speed, its static data (type 5) at the start and every 6 minutes.
    /// Nothing for a ship that is not a target of this bridge.
    pub fn on_target(&mut self, ship: usize, st: &ShipState) -> Vec<String> {
        let k = st.time.step;
        let o = self.own_ship(st);
        let (every, static_every) = (self.ais_every_steps, self.static_every_steps);
        let Some(t) = self
            .targets
            .iter_mut()
            .find(|t| t.ship == ship && !t.on_track)
        else {
            return vec![];
        };
        let mut out = vec![];
        if k.is_multiple_of(every) {
            out.push(t.position_report(
                (o.lat_deg, o.lon_deg),
                (o.sog_kn, o.cog_deg.rem_euclid(360.0)),
                o.heading_deg,
                o.rot_deg_min,
                &o.utc,
            ));
        }
        if k.is_multiple_of(static_every) {
            out.extend(t.static_report());
        }
        *self.stats.sent.entry("VDM".into()).or_default() += out.len() as u64;
        out
    }

    /// The AIS reports due at the own ship's step of a target on its track.
    fn track_reports(&mut self, st: &ShipState) -> Vec<String> {
        let k = st.time.step;
        let mut out = vec![];
        for i in 0..self.targets.len() {
            if !self.targets[i].on_track {
                continue;
            }
            if k.is_multiple_of(self.ais_every_steps) {
                out.push(self.track_position(i, st));
            }
            if k.is_multiple_of(self.static_every_steps) {
                out.extend(self.targets[i].static_report());
            }
        }
        *self.stats.sent.entry("VDM".into()).or_default() += out.len() as u64;
        out
    }

    /// The orders in force.
    pub fn held(&self) -> &Held {
        &self.held
    }

    /// The controller's latest command (for HTD's echo).
    pub fn on_command(&mut self, c: &Command) {
        self.command = Some(*c);
    }

    /// What the own ship's sensors show with the plant in state `st`.
    pub fn own_ship(&self, st: &ShipState) -> OwnShip {
        let (cn, ce) = geometry::current_fps(&self.s);
        let (sp, cp) = st.heading_rad.sin_cos();
        let (u, v) = (st.surge_fps, st.sway_fps);
        let (vn, ve) = (u * cp - v * sp + cn, u * sp + v * cp + ce);
        let (lat, lon) = self.geo.lat_lon_deg(st.x_north_ft, st.y_east_ft);
        // Apparent wind: the air's velocity relative to the ship (the wind
        // blows toward from_deg + 180), and the direction it comes from,
        // relative to the bow.
        let w = &self.s.scenario.wind;
        let (sf, cf) = w.from_deg.to_radians().sin_cos();
        let wf = w.speed_kn * FPS_PER_KN;
        let (an, ae) = (-wf * cf - vn, -wf * sf - ve);
        let from = (-ae).atan2(-an) - st.heading_rad;
        OwnShip {
            utc: self.geo.utc(st.time.t_ns),
            lat_deg: lat,
            lon_deg: lon,
            sog_kn: vn.hypot(ve) / FPS_PER_KN,
            cog_deg: ve.atan2(vn).to_degrees(),
            heading_deg: st.heading_rad.to_degrees(),
            rot_deg_min: st.yaw_rate_rad_s.to_degrees() * 60.0,
            rudder_iec_deg: -st.rudder_deg,
            shaft_rpm: st.shaft_rps * 60.0,
            wind_rel_deg: from.to_degrees(),
            wind_rel_kn: an.hypot(ae) / FPS_PER_KN,
        }
    }

    /// Every sentence due at the plant's step `st.time.step`, in order.
    pub fn on_plant(&mut self, st: &ShipState) -> Vec<String> {
        let k = st.time.step;
        let o = self.own_ship(st);
        let mut out = vec![];
        for (kind, every) in self.schedule.clone() {
            if every == 0 || !k.is_multiple_of(every) {
                continue;
            }
            let line = if kind == "HTD" {
                if !self.steering {
                    continue;
                }
                htd(&self.steering_state(&o), &self.talkers.steering)
            } else {
                match encode(kind, &o, &self.talkers) {
                    Some(l) => l,
                    None => continue,
                }
            };
            *self.stats.sent.entry(kind.into()).or_default() += 1;
            out.push(line);
        }
        out.extend(self.track_reports(st));
        let (after_s, first_s) = self.n.silence_limits_sim_s();
        if self.steering
            && !self.silent_reported
            && silent(&self.held, st.time.t_ns, after_s, first_s)
        {
            self.silent_reported = true;
            let detail = format!(
                "no valid command for {} s of wall time ({after_s} s simulated) from {}; on_silent = {}",
                self.n.silent_after_s,
                self.held
                    .device
                    .clone()
                    .unwrap_or_else(|| crate::device::source_name(&self.n)),
                self.n.on_silent
            );
            self.event("controller_silent", st.time.t_s(), detail);
            self.raise_alarm(st.time.t_ns);
        }
        out.extend(self.alarm_line(k));
        out
    }

    /// The steering alarm stands from `t_ns` (sent at the next step).
    fn raise_alarm(&mut self, t_ns: i64) {
        if self.alarm.is_some_and(|a| a.condition == 'A') {
            return;
        }
        self.alarm = Some(Alarm {
            since_t_ns: t_ns,
            condition: 'A',
            acknowledged: false,
            due_step: 0,
        });
        self.event(
            "alarm",
            t_ns as f64 * 1e-9,
            format!("ALR {STEERING_ALARM:03}: steering command lost"),
        );
    }

    /// ALR at step `k`, if due: on a change, and every ALARM_REPEAT_S
    /// while the alarm stands; a cleared alarm is sent once (condition V).
    fn alarm_line(&mut self, k: u64) -> Option<String> {
        let a = self.alarm.as_mut()?;
        if k < a.due_step {
            return None;
        }
        let utc = crate::sentences::hhmmss(&self.geo.utc(a.since_t_ns));
        let line = alr(&utc, a.condition, a.acknowledged, &self.talkers.steering);
        if a.condition == 'V' {
            self.alarm = None;
        } else {
            let every = (ALARM_REPEAT_S / self.s.clock().dt_s()).round() as u64;
            a.due_step = k + every.max(1);
        }
        *self.stats.sent.entry("ALR".into()).or_default() += 1;
        Some(line)
    }

    /// HTD's fields: the order in force and who gives it. The device's
    /// (R rudder, H heading from an external source) until it falls
    /// silent; then the simulator's own autopilot holding or its fallback
    /// (S, stand-alone heading control, its heading to steer).
    fn steering_state(&self, o: &OwnShip) -> Steering {
        let c = self.command.unwrap_or_default();
        let own = self.silent_reported && self.n.on_silent != "fail";
        let (mode, hts) = match self.held.steer {
            _ if own => ('S', Some(c.heading_cmd_rad.to_degrees().rem_euclid(360.0))),
            Some(Order::Rudder { .. }) => ('R', None),
            Some(Order::Heading { heading_deg, mode }) => {
                (if mode == 'A' { 'H' } else { mode }, Some(heading_deg))
            }
            _ => ('M', None),
        };
        Steering {
            mode,
            rudder_iec_deg: -c.rudder_cmd_deg,
            rudder_limit_deg: self.s.hull.rudder.stop_deg,
            heading_to_steer_deg: hts,
            heading_deg: o.heading_deg,
        }
    }

    /// Target `i`'s position report on its track at the own ship's time.
    fn track_position(&self, i: usize, st: &ShipState) -> String {
        let t_s = st.time.t_s();
        let (n, e) = geometry::supply_position_ft(&self.s, t_s);
        let sup = &self.s.scenario.supply;
        self.targets[i].position_report(
            self.geo.lat_lon_deg(n, e),
            (sup.speed_kn, sup.course_deg),
            sup.course_deg,
            0.0,
            &self.geo.utc(st.time.t_ns),
        )
    }

    fn event(&mut self, event: &str, t_s: f64, detail: String) {
        self.stats.events.push(BridgeEvent {
            event: event.into(),
            t_s,
            detail,
        });
    }

    /// A line from `who` at simulated time `t_ns` (the latest step the bridge has seen).
    pub fn on_line(&mut self, who: &Client, line: &[u8], t_ns: i64) -> Verdict {
        self.stats.received += 1;
        let v = self.judge(who, line, t_ns);
        match &v {
            Verdict::Applied(_) => {}
            Verdict::Ignored => self.stats.ignored += 1,
            Verdict::Rejected(why, detail) => self.stats.reject(*why, line, detail),
        }
        v
    }

    fn judge(&mut self, who: &Client, line: &[u8], t_ns: i64) -> Verdict {
        let p = match parse(line) {
            Ok(p) => p,
            Err(why) => return Verdict::Rejected(why, format!("{} from {}", why.name(), who.name)),
        };
        if p.kind == "ACK" {
            return self.acknowledge(who, &p, t_ns);
        }
        let order = match order_of(&p, self.n.full_ahead_kn) {
            Ok(Some(o)) => o,
            Ok(None) => return Verdict::Ignored,
            Err((why, detail)) => return Verdict::Rejected(why, detail),
        };
        if let Err(why) = self.may_steer(who) {
            return Verdict::Rejected(Reject::Refused, why);
        }
        if self.helm.is_none() {
            self.event(
                "helm_taken",
                t_ns as f64 * 1e-9,
                format!(
                    "{} holds the helm (nmea.device = {})",
                    who.name, self.n.device
                ),
            );
            self.helm = Some(who.clone());
        }
        match order {
            Order::Engine { .. } => self.held.engine = Some(order),
            _ => self.held.steer = Some(order),
        }
        self.held.last_t_ns = Some(t_ns);
        self.held.device = Some(who.name.clone());
        // Commanded again: the helm is no longer lost.
        self.silent_reported = false;
        if let Some(a) = self.alarm.as_mut().filter(|a| a.condition == 'A') {
            *a = Alarm {
                since_t_ns: t_ns,
                condition: 'V',
                acknowledged: a.acknowledged,
                due_step: 0,
            };
            self.event(
                "alarm_cleared",
                t_ns as f64 * 1e-9,
                format!("{} commands again", who.name),
            );
        }
        *self.stats.applied.entry(p.kind.into()).or_default() += 1;
        Verdict::Applied(self.held.clone())
    }

    /// ACK (IEC 61162-1) from `who`: the standing steering alarm is
    /// acknowledged (and sent again so); an ACK of no standing alarm is
    /// refused as not applicable.
    fn acknowledge(&mut self, who: &Client, p: &crate::frame::Parsed, t_ns: i64) -> Verdict {
        let id = p.field(0).trim().parse::<u32>().ok();
        match self.alarm.as_mut() {
            Some(a) if id == Some(STEERING_ALARM) && a.condition == 'A' => {
                if !a.acknowledged {
                    a.acknowledged = true;
                    a.due_step = 0;
                    self.event(
                        "alarm_acknowledged",
                        t_ns as f64 * 1e-9,
                        format!("ALR {STEERING_ALARM:03} by {}", who.name),
                    );
                }
                // Not a command: counted as ignored, recorded as the event.
                Verdict::Ignored
            }
            _ => Verdict::Rejected(
                Reject::Unapplicable,
                format!("ACK {} from {}: no such alarm stands", p.field(0), who.name),
            ),
        }
    }

    /// Whether `who` may give commands now (docs/hil.md, "Who may steer").
    fn may_steer(&self, who: &Client) -> Result<(), String> {
        if !self.steering {
            return Err(format!(
                "{}: the run's controller is `{}`, not `nmea`: the bridge is read-only",
                who.name, self.s.scenario.controller
            ));
        }
        if self.n.command_from != "server" && !who.command_channel {
            return Err(format!(
                "{}: commands come from {} only (nmea.command_from)",
                who.name, self.n.command_from
            ));
        }
        if let Some(h) = &self.helm {
            if h != who {
                return Err(format!("{}: {} holds the helm", who.name, h.name));
            }
            return Ok(());
        }
        match self.n.device.parse::<std::net::IpAddr>() {
            Ok(ip) if who.ip != Some(ip) => Err(format!(
                "{}: only the device at {ip} may steer (nmea.device)",
                who.name
            )),
            _ => Ok(()),
        }
    }

    /// `who` is gone: if it held the helm, the helm is free again (the
    /// orders in force stay until the next device's, or the silence rule).
    pub fn on_disconnect(&mut self, who: &Client, t_ns: i64) {
        if self.helm.as_ref() == Some(who) {
            self.helm = None;
            self.event(
                "helm_released",
                t_ns as f64 * 1e-9,
                format!("{} disconnected", who.name),
            );
            self.raise_alarm(t_ns);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use unrep_msgs::config::Nmea;

    fn scenario(controller: &str) -> ResolvedScenario {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios");
        let mut s =
            unrep_msgs::config::load_scenario(&dir.join("unrep-calm.toml"), None, None).unwrap();
        s.scenario.nmea = Some(Nmea::default());
        s.with_controller(controller)
    }

    fn client(port: u16) -> Client {
        Client {
            name: format!("tcp://127.0.0.1:{port}"),
            ip: Some([127, 0, 0, 1].into()),
            command_channel: false,
        }
    }

    #[test]
    fn rates_follow_real_sensors_and_ais_follows_m1371() {
        let s = scenario("conning-officer");
        let mut b = Bridge::new(&s);
        let mut st = unrep_msgs::geometry::initial_ship_state(&s);
        let mut count: BTreeMap<String, u64> = BTreeMap::new();
        // 60 s at 20 Hz.
        for k in 0..1200 {
            st.time = s.clock().at(k);
            for l in b.on_plant(&st) {
                *count.entry(l[3..6].to_string()).or_default() += 1;
            }
        }
        assert_eq!(count["RMC"], 60);
        assert_eq!(count["HDT"], 600);
        // The supply ship at 14 kn: a report every 10 s (6 in 60 s), static
        // data at the start (two fragments); no HTD while the bridge only watches.
        assert_eq!(s.scenario.supply.speed_kn, 14.0);
        assert_eq!(count["VDM"], 6 + 2);
        assert!(!count.contains_key("HTD"));
    }

    #[test]
    fn apparent_wind_from_ahead_adds_the_ships_speed() {
        let mut s = scenario("conning-officer");
        s.scenario.wind.speed_kn = 10.0;
        s.scenario.wind.from_deg = 90.0;
        let b = Bridge::new(&s);
        let mut st = unrep_msgs::geometry::initial_ship_state(&s);
        st.heading_rad = 90f64.to_radians();
        st.surge_fps = 15.0 * FPS_PER_KN;
        let o = b.own_ship(&st);
        assert!((o.wind_rel_kn - 25.0).abs() < 1e-9, "{}", o.wind_rel_kn);
        assert!(
            o.wind_rel_deg
                .rem_euclid(360.0)
                .min(360.0 - o.wind_rel_deg.rem_euclid(360.0))
                < 1e-9
        );
        assert!((o.cog_deg - 90.0).abs() < 1e-9 && (o.sog_kn - 15.0).abs() < 1e-9);
    }

    #[test]
    fn one_device_holds_the_helm_and_a_second_client_is_refused() {
        let s = scenario("nmea");
        let mut b = Bridge::new(&s);
        let ror = |deg: f64| crate::frame::frame('$', &format!("IIROR,{deg:.1},A,,V,B"));
        let (a, c) = (client(5000), client(5001));
        assert!(matches!(
            b.on_line(&a, ror(-5.0).as_bytes(), 1),
            Verdict::Applied(_)
        ));
        let v = b.on_line(&c, ror(10.0).as_bytes(), 2);
        assert!(matches!(v, Verdict::Rejected(Reject::Refused, _)), "{v:?}");
        assert_eq!(
            b.held().steer,
            Some(Order::Rudder {
                rudder_cmd_deg: 5.0
            })
        );
        assert_eq!(b.stats.rejected["refused"], 1);
        // The holder leaves: the next device takes the helm, recorded.
        b.on_disconnect(&a, 3);
        assert!(matches!(
            b.on_line(&c, ror(10.0).as_bytes(), 4),
            Verdict::Applied(_)
        ));
        let ev: Vec<_> = b.stats.events.iter().map(|e| e.event.as_str()).collect();
        assert_eq!(
            ev,
            [
                "helm_taken",
                "helm_released",
                "alarm",
                "helm_taken",
                "alarm_cleared"
            ]
        );
        // A bridge that only watches refuses every command.
        let mut w = Bridge::new(&scenario("conning-officer"));
        assert!(matches!(
            w.on_line(&a, ror(1.0).as_bytes(), 1),
            Verdict::Rejected(Reject::Refused, _)
        ));
    }

    /// The ALR lines among `lines`: (condition, acknowledgement).
    fn alarms(lines: &[String]) -> Vec<(&str, &str)> {
        lines
            .iter()
            .filter_map(|l| {
                let p = parse(l.as_bytes()).ok()?;
                (p.kind == "ALR").then(|| {
                    assert_eq!(p.field(1), "001", "{l}");
                    let f: Vec<&str> = l.split(['*', ',']).collect();
                    (f[3], f[4])
                })
            })
            .collect()
    }

    /// Issue 31: the helm lost (the holder disconnects, or falls silent):
    /// every client is sent ALR 001 at once and every 30 s, an ACK
    /// acknowledges it, a device's next command clears it; HTD shows the
    /// simulator's own heading control (S) while it holds.
    #[test]
    fn a_lost_helm_raises_an_alarm_that_is_acknowledged_and_cleared() {
        let s = scenario("nmea");
        let mut b = Bridge::new(&s);
        let ror = |deg: f64| crate::frame::frame('$', &format!("IIROR,{deg:.1},A,,V,B"));
        let ack = |id: &str| crate::frame::frame('$', &format!("IIACK,{id}"));
        let (a, c) = (client(5000), client(5001));
        let mut st = unrep_msgs::geometry::initial_ship_state(&s);
        let mut sail = |b: &mut Bridge, from: u64, to: u64| {
            let mut out = vec![];
            for k in from..to {
                st.time = s.clock().at(k);
                out.extend(b.on_plant(&st));
            }
            out
        };
        assert!(matches!(
            b.on_line(&a, ror(-5.0).as_bytes(), 0),
            Verdict::Applied(_)
        ));
        assert!(alarms(&sail(&mut b, 0, 20)).is_empty());
        b.on_disconnect(&a, s.clock().at(20).t_ns);
        // At once, then again 30 s (600 steps) later: standing, unacknowledged.
        let out = sail(&mut b, 20, 20 + 601);
        assert_eq!(alarms(&out), [("A", "V"); 2]);
        assert!(matches!(
            b.on_line(&c, ack("002").as_bytes(), 0),
            Verdict::Rejected(Reject::Unapplicable, _)
        ));
        assert!(matches!(
            b.on_line(&c, ack("001").as_bytes(), 0),
            Verdict::Ignored
        ));
        assert_eq!(alarms(&sail(&mut b, 621, 622)), [("A", "A")]);
        // Silent past 5 s: HTD shows the simulator's own heading control.
        let htd = sail(&mut b, 622, 700)
            .into_iter()
            .filter(|l| l[3..6] == *"HTD")
            .last()
            .unwrap();
        assert_eq!(parse(htd.as_bytes()).unwrap().field(3), "S", "{htd}");
        // A device commands again: the alarm is sent once more, normal.
        assert!(matches!(
            b.on_line(&c, ror(1.0).as_bytes(), s.clock().at(700).t_ns),
            Verdict::Applied(_)
        ));
        assert_eq!(alarms(&sail(&mut b, 700, 790)), [("V", "A")]);
        // And silent again 5 s later: a new alarm, unacknowledged.
        assert_eq!(alarms(&sail(&mut b, 790, 900)), [("A", "V")]);
        let ev: Vec<_> = b.stats.events.iter().map(|e| e.event.as_str()).collect();
        assert!(
            ev == [
                "helm_taken",
                "helm_released",
                "alarm",
                // The orders in force run out 5 s after the last (the
                // alarm already stands: not raised twice).
                "controller_silent",
                "alarm_acknowledged",
                "helm_taken",
                "alarm_cleared",
                "controller_silent",
                "alarm"
            ],
            "{ev:?}"
        );
    }
}
