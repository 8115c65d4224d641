//! The supply ship as an AIS target (ITU-R M.1371-5 Annex 8; IEC 61162-1
//! VDM encapsulation): position reports (message 1) and static and voyage
//! data (message 5, two fragments), armoured six bits to a character.

use crate::frame::frame;

/// Bits, most significant first.
#[derive(Default)]
struct Bits(Vec<bool>);

impl Bits {
    fn push(&mut self, v: u64, n: u32) {
        for i in (0..n).rev() {
            self.0.push((v >> i) & 1 == 1);
        }
    }
    /// Two's complement in `n` bits.
    fn push_signed(&mut self, v: i64, n: u32) {
        self.push((v as u64) & ((1u64 << n) - 1), n);
    }
    /// Six-bit ASCII (M.1371 Table 47: `@A..Z[\]^_ !"#..?`), padded with `@`.
    fn push_text(&mut self, s: &str, chars: usize) {
        for c in s.bytes().chain(std::iter::repeat(b'@')).take(chars) {
            let c = c.to_ascii_uppercase();
            let v = match c {
                64..=95 => c - 64,
                32..=63 => c,
                _ => 0,
            };
            self.push(u64::from(v), 6);
        }
    }
    /// Armoured payload and its fill bits.
    fn armour(&self) -> (String, u8) {
        let fill = (6 - self.0.len() % 6) % 6;
        let mut out = String::new();
        for chunk in self.0.chunks(6) {
            let mut v = 0u8;
            for i in 0..6 {
                v = (v << 1) | u8::from(chunk.get(i).copied().unwrap_or(false));
            }
            out.push(char::from(if v < 40 { v + 48 } else { v + 56 }));
        }
        (out, fill as u8)
    }
}

/// A position report of a Class A station (message 1), with the
/// "not available" values of M.1371 where a field is `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    pub mmsi: u32,
    /// Navigational status (0 under way using engine, 3 restricted manoeuvrability, 15 undefined).
    pub status: u8,
    /// Rate of turn [deg/min] (None: 128, not available).
    pub rot_deg_min: Option<f64>,
    /// Speed over ground [kn] (None: 1023).
    pub sog_kn: Option<f64>,
    pub high_accuracy: bool,
    /// Position [deg] (None: 181 E, 91 N).
    pub lat_lon_deg: Option<(f64, f64)>,
    /// Course over ground [deg] (None: 3600).
    pub cog_deg: Option<f64>,
    /// True heading [deg] (None: 511).
    pub heading_deg: Option<u16>,
    /// UTC second of the report (None: 60).
    pub second: Option<u8>,
}

/// Message 1 as one `!--VDM` sentence on channel A.
pub fn position_report(p: &Position, talker: &str) -> String {
    let mut b = Bits::default();
    b.push(1, 6);
    b.push(0, 2);
    b.push(u64::from(p.mmsi), 30);
    b.push(u64::from(p.status.min(15)), 4);
    // ROT_AIS = 4.733 sqrt(ROT_sensor) with its sign, +-126 beyond 708 deg/min.
    let rot = p.rot_deg_min.map_or(-128, |r| {
        let a = (4.733 * r.abs().sqrt()).round().min(126.0) as i64;
        if r < 0.0 {
            -a
        } else {
            a
        }
    });
    b.push_signed(rot, 8);
    b.push(
        p.sog_kn
            .map_or(1023, |s| ((s * 10.0).round() as u64).min(1022)),
        10,
    );
    b.push(u64::from(p.high_accuracy), 1);
    let (lon, lat) = p
        .lat_lon_deg
        .map_or((181 * 600_000, 91 * 600_000), |(la, lo)| {
            (
                (lo * 600_000.0).round() as i64,
                (la * 600_000.0).round() as i64,
            )
        });
    b.push_signed(lon, 28);
    b.push_signed(lat, 27);
    b.push(
        p.cog_deg.map_or(3600, |c| {
            ((c.rem_euclid(360.0) * 10.0).round() as u64) % 3600
        }),
        12,
    );
    b.push(p.heading_deg.map_or(511, |h| u64::from(h % 360)), 9);
    b.push(u64::from(p.second.unwrap_or(60).min(63)), 6);
    b.push(0, 2); // manoeuvre indicator: not available
    b.push(0, 3); // spare
    b.push(0, 1); // RAIM not in use
    b.push(0, 19); // radio status (SOTDMA; the simulator has no slots)
    let (payload, fill) = b.armour();
    frame('!', &format!("{talker}VDM,1,1,,A,{payload},{fill}"))
}

/// Static and voyage related data (message 5).
#[derive(Debug, Clone, PartialEq)]
pub struct Static {
    pub mmsi: u32,
    pub imo: u32,
    pub call_sign: String,
    pub name: String,
    pub ship_type: u8,
    /// Distances of the position reference to bow, stern, port, starboard [m].
    pub to_bow_m: u16,
    pub to_stern_m: u16,
    pub to_port_m: u8,
    pub to_starboard_m: u8,
    /// Position fixing device (1 GPS).
    pub epfd: u8,
    /// ETA (month, day, hour, minute); None: not available (0, 0, 24, 60).
    pub eta: Option<(u8, u8, u8, u8)>,
    /// Static draught [m].
    pub draught_m: f64,
    pub destination: String,
}

/// Message 5 as two `!--VDM` sentences sharing sequence id `seq` (0-9), on channel `channel`.
pub fn static_report(s: &Static, talker: &str, seq: u8, channel: char) -> [String; 2] {
    let mut b = Bits::default();
    b.push(5, 6);
    b.push(0, 2);
    b.push(u64::from(s.mmsi), 30);
    b.push(2, 2); // AIS version 2: ITU-R M.1371-5
    b.push(u64::from(s.imo), 30);
    b.push_text(&s.call_sign, 7);
    b.push_text(&s.name, 20);
    b.push(u64::from(s.ship_type), 8);
    b.push(u64::from(s.to_bow_m.min(511)), 9);
    b.push(u64::from(s.to_stern_m.min(511)), 9);
    b.push(u64::from(s.to_port_m.min(63)), 6);
    b.push(u64::from(s.to_starboard_m.min(63)), 6);
    b.push(u64::from(s.epfd), 4);
    let (mo, d, h, mi) = s.eta.unwrap_or((0, 0, 24, 60));
    b.push(u64::from(mo), 4);
    b.push(u64::from(d), 5);
    b.push(u64::from(h), 5);
    b.push(u64::from(mi), 6);
    b.push(((s.draught_m * 10.0).round() as u64).min(255), 8);
    b.push_text(&s.destination, 20);
    b.push(0, 1); // DTE available
    b.push(0, 1); // spare
    let (payload, fill) = b.armour();
    let (a, z) = payload.split_at(60);
    [
        frame('!', &format!("{talker}VDM,2,1,{seq},{channel},{a},0")),
        frame('!', &format!("{talker}VDM,2,2,{seq},{channel},{z},{fill}")),
    ]
}

/// Reporting interval of a Class A station under way and not changing
/// course (ITU-R M.1371-5 Annex 1, Table 1): 10 s at 0-14 kn, 6 s at
/// 14-23 kn, 2 s above 23 kn [s].
pub fn reporting_interval_s(sog_kn: f64) -> f64 {
    if sog_kn <= 14.0 {
        10.0
    } else if sog_kn <= 23.0 {
        6.0
    } else {
        2.0
    }
}

/// Static data are sent every 6 minutes (M.1371-5 Annex 1, Table 2).
pub const STATIC_INTERVAL_S: f64 = 360.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// pyais 3.3.1 wrote these (shared/notes/nmea-hil.md section 5 and 7),
    /// and gpsd decoded them to the fields below.
    #[test]
    fn pyais_reference_messages_are_reproduced_bit_for_bit() {
        let p = Position {
            mmsi: 366_999_001,
            status: 0,
            rot_deg_min: Some(0.0),
            sog_kn: Some(12.0),
            high_accuracy: true,
            // gpsd: lat 22100270, lon -45500000 in 1/10000 min.
            lat_lon_deg: Some((22_100_270.0 / 600_000.0, -45_500_000.0 / 600_000.0)),
            cog_deg: Some(90.0),
            heading_deg: Some(90),
            second: Some(0),
        };
        assert_eq!(
            position_report(&p, "AI"),
            "!AIVDM,1,1,,A,15Mwmn@01prTo=0E4q;SQ2l00000,0*39\r\n"
        );
        let s = Static {
            mmsi: 366_999_001,
            imo: 9_999_999,
            call_sign: "NSUP1".into(),
            name: "USNS SUPPLY SIM".into(),
            ship_type: 55,
            to_bow_m: 150,
            to_stern_m: 50,
            to_port_m: 15,
            to_starboard_m: 15,
            epfd: 1,
            eta: Some((6, 15, 12, 0)),
            draught_m: 9.5,
            destination: "UNREP STATION".into(),
        };
        // pyais 3.3.1 `encode_dict` of these fields with ais_version 2
        // (M.1371-5) gives this payload (as !AIVDO; 0 gave `...Mwmn@2...`,
        // the payload before); the checksum by Python's reduce(xor).
        let [a, b] = static_report(&s, "AI", 1, 'B');
        assert_eq!(
            a,
            "!AIVDM,2,1,1,B,55MwmnH2HUWtq=E3401E<q>1=E10iV1<Tl00000oBhj??5Wd0GmCTQD84m0E,0*04\r\n"
        );
        assert_eq!(b, "!AIVDM,2,2,1,B,2CkP0000000,2*6C\r\n");
    }

    #[test]
    fn not_available_values_fit_their_fields() {
        let p = Position {
            mmsi: 999_999_999,
            status: 15,
            rot_deg_min: None,
            sog_kn: None,
            high_accuracy: false,
            lat_lon_deg: None,
            cog_deg: None,
            heading_deg: None,
            second: None,
        };
        let s = position_report(&p, "AI");
        let payload = s.split(',').nth(5).unwrap();
        assert_eq!(payload.len(), 28, "{s}");
        assert_eq!(reporting_interval_s(15.0), 6.0);
        assert_eq!(reporting_interval_s(14.0), 10.0);
        assert_eq!(reporting_interval_s(25.0), 2.0);
    }
}
