//! The own ship's sentences (IEC 61162-1; field layouts in docs/hil.md,
//! "Sentences"). Each encoder takes an [`OwnShip`] and returns one framed
//! sentence. Signs follow IEC 61162-1: RSA and ROT negative to port.

use crate::frame::frame;
use chrono::{DateTime, Datelike, Timelike, Utc};

/// What the own ship's sensors show at one instant, in the units NMEA
/// carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnShip {
    pub utc: DateTime<Utc>,
    pub lat_deg: f64,
    pub lon_deg: f64,
    /// Speed and course over ground [kn, deg true].
    pub sog_kn: f64,
    pub cog_deg: f64,
    /// True heading [deg], 0-360.
    pub heading_deg: f64,
    /// Rate of turn [deg/min], negative bow to port.
    pub rot_deg_min: f64,
    /// Rudder angle [deg], IEC sign: negative to port.
    pub rudder_iec_deg: f64,
    /// Shaft speed [rev/min].
    pub shaft_rpm: f64,
    /// Relative wind: angle from the bow clockwise [deg] and speed [kn].
    pub wind_rel_deg: f64,
    pub wind_rel_kn: f64,
}

/// The talkers of each group of sentences, and the GNSS quality.
#[derive(Debug, Clone, PartialEq)]
pub struct Talkers {
    pub gnss: String,
    pub heading: String,
    pub steering: String,
    pub engine: String,
    pub wind: String,
    /// Quality 8 / mode S (simulator) instead of 1 / A.
    pub simulator: bool,
}

impl Talkers {
    pub fn of(n: &unrep_msgs::config::Nmea) -> Talkers {
        Talkers {
            gnss: n.talker_gnss.clone(),
            heading: n.talker_heading.clone(),
            steering: n.talker_steering.clone(),
            engine: n.talker_engine.clone(),
            wind: n.talker_wind.clone(),
            simulator: n.gnss_quality == "simulator",
        }
    }
    fn mode(&self) -> &'static str {
        if self.simulator {
            "S"
        } else {
            "A"
        }
    }
}

/// `hhmmss.ss` (hundredths truncated).
pub fn hhmmss(t: &DateTime<Utc>) -> String {
    format!(
        "{:02}{:02}{:02}.{:02}",
        t.hour(),
        t.minute(),
        t.second(),
        t.nanosecond().min(999_999_999) / 10_000_000
    )
}

/// `ddmm.mmmmmm,N` or `dddmm.mmmmmm,E`: degrees and minutes to a millionth
/// of a minute (1.9 mm of latitude), rounded so that 59.9999999 carries.
pub fn angle(value_deg: f64, deg_digits: usize, pos: char, neg: char) -> String {
    let micro_min = (value_deg.abs() * 60.0e6).round() as u64;
    let (deg, min) = (micro_min / 60_000_000, micro_min % 60_000_000);
    let hemi = if value_deg < 0.0 { neg } else { pos };
    format!(
        "{deg:0w$}{:02}.{:06},{hemi}",
        min / 1_000_000,
        min % 1_000_000,
        w = deg_digits
    )
}

/// An angle wrapped into [0, 360), printed with `dp` decimals (never 360.0).
pub fn bearing(deg: f64, dp: usize) -> String {
    let w = deg.rem_euclid(360.0);
    let s = format!("{w:.dp$}");
    if s.starts_with("360") {
        format!("{:.dp$}", 0.0)
    } else {
        s
    }
}

fn latlon(o: &OwnShip) -> String {
    format!(
        "{},{}",
        angle(o.lat_deg, 2, 'N', 'S'),
        angle(o.lon_deg, 3, 'E', 'W')
    )
}

/// `v` with `decimals` decimals, and no sign where it rounds to zero (a
/// rudder at rest is `0.00`, not `-0.00`).
fn signed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
}

/// Encodes sentence `kind` ("RMC", ...) of the own ship; None for a kind
/// that is not an own-ship sentence (HTD has its own encoder).
pub fn encode(kind: &str, o: &OwnShip, t: &Talkers) -> Option<String> {
    let u = &o.utc;
    let sog = o.sog_kn.clamp(0.0, 999.9);
    let body = match kind {
        // RMC: time, status, lat, lon, SOG kn, COG true, ddmmyy, magnetic
        // variation (none), mode, and NMEA 4.10's navigational status (S:
        // safe; the simulator's fix has no integrity alarm).
        "RMC" => format!(
            "{}RMC,{},A,{},{sog:.2},{},{:02}{:02}{:02},,,{},S",
            t.gnss,
            hhmmss(u),
            latlon(o),
            bearing(o.cog_deg, 2),
            u.day(),
            u.month(),
            u.year() % 100,
            t.mode()
        ),
        // GGA: time, lat, lon, quality, satellites, HDOP, altitude, geoid separation.
        "GGA" => format!(
            "{}GGA,{},{},{},12,0.8,0.0,M,0.0,M,,",
            t.gnss,
            hhmmss(u),
            latlon(o),
            if t.simulator { 8 } else { 1 }
        ),
        "VTG" => format!(
            "{}VTG,{},T,,M,{sog:.2},N,{:.2},K,{}",
            t.gnss,
            bearing(o.cog_deg, 2),
            sog * 1.852,
            t.mode()
        ),
        "ZDA" => format!(
            "{}ZDA,{},{:02},{:02},{:04},00,00",
            t.gnss,
            hhmmss(u),
            u.day(),
            u.month(),
            u.year()
        ),
        "HDT" => format!("{}HDT,{},T", t.heading, bearing(o.heading_deg, 2)),
        "THS" => format!(
            "{}THS,{},{}",
            t.heading,
            bearing(o.heading_deg, 2),
            t.mode()
        ),
        "ROT" => format!(
            "{}ROT,{},A",
            t.heading,
            signed(o.rot_deg_min.clamp(-9999.0, 9999.0), 2)
        ),
        // RSA: starboard (or single) rudder, status, port rudder, status.
        "RSA" => format!("{}RSA,{},A,,V", t.steering, signed(o.rudder_iec_deg, 2)),
        // RPM: source S (shaft), number 0 (single or centre), rpm, pitch (fixed: empty), status.
        "RPM" => format!(
            "{}RPM,S,0,{:.1},,A",
            t.engine,
            o.shaft_rpm.clamp(-9999.0, 9999.0)
        ),
        "MWV" => format!(
            "{}MWV,{},R,{:.1},N,A",
            t.wind,
            bearing(o.wind_rel_deg, 1),
            o.wind_rel_kn.clamp(0.0, 999.0)
        ),
        _ => return None,
    };
    Some(frame('$', &body))
}

/// The steering state the simulator echoes to a commanding device (HTD):
/// the order in force (rudder or heading to steer), its mode, the limits
/// and the vessel's heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steering {
    /// `R` rudder, `H` heading control, `S` stand-alone heading, `T` track, `M` manual (no device order).
    pub mode: char,
    /// Ordered rudder [deg], IEC sign (negative to port).
    pub rudder_iec_deg: f64,
    pub rudder_limit_deg: f64,
    /// Heading to steer [deg], if the mode has one.
    pub heading_to_steer_deg: Option<f64>,
    pub heading_deg: f64,
}

/// HTD (IEC 61162-1): override, commanded rudder with L/R, steering mode,
/// turn mode, rudder limit, off-heading limit, radius, rate of turn, heading
/// to steer, off-track limit, track, reference, rudder / off-heading /
/// off-track status, vessel heading.
pub fn htd(s: &Steering, talker: &str) -> String {
    let side = if s.rudder_iec_deg < 0.0 { 'L' } else { 'R' };
    // Rudder status: V once the order is at the rudder limit (IEC 61162-1:
    // "A = within limits, V = limit reached or exceeded").
    let rudder_status = if s.rudder_iec_deg.abs() >= s.rudder_limit_deg {
        'V'
    } else {
        'A'
    };
    let hts = s
        .heading_to_steer_deg
        .map(|h| bearing(h, 1))
        .unwrap_or_default();
    let body = format!(
        "{talker}HTD,V,{:.1},{side},{},N,{:.0},,,,{hts},,,T,{rudder_status},A,A,{}",
        s.rudder_iec_deg.abs().min(99.9),
        s.mode,
        s.rudder_limit_deg.min(99.0),
        bearing(s.heading_deg, 1)
    );
    frame('$', &body)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{parse, MAX_LEN};

    fn ship() -> OwnShip {
        OwnShip {
            utc: unrep_msgs::geo::parse_utc("2026-06-15T12:00:00Z").unwrap(),
            lat_deg: 36.833333333333336,
            lon_deg: -75.83333333333333,
            sog_kn: 12.0,
            cog_deg: 90.0,
            heading_deg: 90.5,
            rot_deg_min: -3.5,
            rudder_iec_deg: -2.0,
            shaft_rpm: 95.0,
            wind_rel_deg: 45.0,
            wind_rel_kn: 18.0,
        }
    }

    fn gpsd_talkers() -> Talkers {
        Talkers::of(&unrep_msgs::config::Nmea::default())
    }

    #[test]
    fn positions_are_degrees_and_minutes_that_carry() {
        assert_eq!(angle(36.833333333333336, 2, 'N', 'S'), "3650.000000,N");
        assert_eq!(angle(-75.83333333333333, 3, 'E', 'W'), "07550.000000,W");
        // 59.99999995 minutes rounds up to the next degree.
        assert_eq!(
            angle(-(10.0 + 59.999_999_95 / 60.0), 2, 'N', 'S'),
            "1100.000000,S"
        );
        assert_eq!(bearing(359.996, 2), "0.00");
        assert_eq!(bearing(-90.0, 1), "270.0");
    }

    #[test]
    fn the_sentences_gpsd_was_fed_in_the_note_are_reproduced_field_for_field() {
        // shared/notes/nmea-hil.md section 7, the lines gpsd decoded (there
        // with 4 decimals of minutes; here 6).
        let o = ship();
        let t = gpsd_talkers();
        assert_eq!(
            encode("RMC", &o, &t).unwrap(),
            frame(
                '$',
                "GPRMC,120000.00,A,3650.000000,N,07550.000000,W,12.00,90.00,150626,,,A,S"
            )
        );
        // Checksum worked out by Python's reduce(xor, body).
        assert_eq!(encode("HDT", &o, &t).unwrap(), "$IIHDT,90.50,T*2E\r\n");
        // RSA and ROT: negative to port, as the note's AGRSA,-2.0 and TIROT,-3.5.
        assert!(encode("RSA", &o, &t)
            .unwrap()
            .starts_with("$IIRSA,-2.00,A,,V*"));
        assert!(encode("ROT", &o, &t)
            .unwrap()
            .starts_with("$IIROT,-3.50,A*"));
        assert!(encode("MWV", &o, &t)
            .unwrap()
            .starts_with("$WIMWV,45.0,R,18.0,N,A*"));
    }

    #[test]
    fn a_rudder_at_rest_has_no_sign_and_htd_flags_the_rudder_limit() {
        let mut o = ship();
        let t = gpsd_talkers();
        for (rudder, rot, want_rsa, want_rot) in [
            (-0.001, -0.004, "$IIRSA,0.00,A,,V*", "$IIROT,0.00,A*"),
            (0.0, -0.0, "$IIRSA,0.00,A,,V*", "$IIROT,0.00,A*"),
            (-0.006, -0.006, "$IIRSA,-0.01,A,,V*", "$IIROT,-0.01,A*"),
        ] {
            o.rudder_iec_deg = rudder;
            o.rot_deg_min = rot;
            let rsa = encode("RSA", &o, &t).unwrap();
            assert!(rsa.starts_with(want_rsa), "{rudder}: {rsa}");
            let r = encode("ROT", &o, &t).unwrap();
            assert!(r.starts_with(want_rot), "{rot}: {r}");
        }
        // HTD's rudder status (the 14th field, after the reference): A
        // within the limit, V at it; the off-heading status stays A.
        for (rudder, want) in [(-9.9, "A"), (10.0, "V"), (-10.0, "V"), (0.0, "A")] {
            let h = htd(
                &Steering {
                    mode: 'R',
                    rudder_iec_deg: rudder,
                    rudder_limit_deg: 10.0,
                    heading_to_steer_deg: None,
                    heading_deg: 90.0,
                },
                "II",
            );
            let p = parse(h.as_bytes()).unwrap();
            assert_eq!(p.kind, "HTD");
            assert_eq!(p.field(12), "T", "{h}");
            assert_eq!(p.field(13), want, "{rudder}: {h}");
            assert_eq!(p.field(14), "A", "{h}");
        }
    }

    #[test]
    fn every_sentence_fits_82_characters_at_the_extremes() {
        let mut o = ship();
        o.lat_deg = -89.999999;
        o.lon_deg = -179.999999;
        o.sog_kn = 1e9;
        o.rot_deg_min = -1e9;
        o.shaft_rpm = -1e9;
        o.wind_rel_kn = 1e9;
        o.rudder_iec_deg = -35.0;
        let t = gpsd_talkers();
        for (k, _) in unrep_msgs::config::NMEA_SENTENCES {
            let Some(s) = encode(k, &o, &t) else {
                continue;
            };
            assert!(s.len() <= MAX_LEN, "{s}");
            let p = parse(s.as_bytes()).unwrap();
            assert_eq!(p.kind, k);
        }
        let h = htd(
            &Steering {
                mode: 'H',
                rudder_iec_deg: -35.0,
                rudder_limit_deg: 35.0,
                heading_to_steer_deg: Some(359.96),
                heading_deg: 12.3,
            },
            "II",
        );
        assert!(
            h.len() <= MAX_LEN && parse(h.as_bytes()).unwrap().fields.len() == 17,
            "{h}"
        );
    }
}
