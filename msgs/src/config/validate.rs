//! Every value check of a scenario file: the first failure names its field.

use super::check::{Checker, ConfigError};
use super::nmea::{Nmea, NMEA_SENTENCES};
use super::scenario::Scenario;
use std::path::Path;

impl Scenario {
    /// Checks every value; the first failure names its field.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let c = Checker { file };
        self.validate_run(&c)?;
        self.validate_ships_and_environment(&c)?;
        self.validate_waves(&c)?;
        self.validate_criteria(&c)?;
        self.validate_conning_officer(&c)?;
        self.validate_periods_and_network(&c)?;
        self.validate_geo(&c)?;
        super::validate_ships::validate(self, file)?;
        self.validate_bridges(&c)?;
        match &self.nmea {
            Some(n) => self.validate_nmea(&c, n),
            None if self.controller == "nmea" => Err(c.fail(
                "controller",
                "\"nmea\"",
                "an NMEA device steers through the bridge: add an [nmea] table (or run with --controller nmea)",
            )),
            None => Ok(()),
        }
    }

    /// Each ship's own bridge (its table checked as `[nmea]` is, its fields
    /// named `ship[i].nmea.*`), no ship with two, no two on one address,
    /// and a bridge for every ship a device steers.
    fn validate_bridges(&self, c: &Checker) -> Result<(), ConfigError> {
        let in_ship = |e: ConfigError, i: usize| match e {
            ConfigError::Value {
                file,
                field,
                value,
                reason,
            } => ConfigError::Value {
                file,
                field: format!("ship[{i}].{field}"),
                value,
                reason,
            },
            other => other,
        };
        let top = self.nmea.as_ref();
        let top_ship = top.map(|n| {
            n.ship.clone().or_else(|| {
                self.ships
                    .iter()
                    .find(|x| x.role == super::ships::Role::Receiver)
                    .map(|x| x.name.clone())
            })
        });
        let mut listen: Vec<(String, &str)> = top
            .map(|n| ("nmea.listen".to_string(), n.listen.as_str()))
            .into_iter()
            .collect();
        for (i, ship) in self.ships.iter().enumerate() {
            let has_top = top_ship
                .as_ref()
                .is_some_and(|t| t.as_deref() == Some(&ship.name));
            let Some(n) = &ship.nmea else {
                if ship.controller.as_deref() == Some("nmea") && !has_top {
                    return Err(c.fail(
                        &format!("ship[{i}].controller"),
                        "\"nmea\"",
                        &format!("ship `{}`: an NMEA device steers through the ship's bridge: give it an [nmea] table ([[ship]] nmea = {{ ... }}, or a top-level [nmea] whose ship it is)", ship.name),
                    ));
                }
                continue;
            };
            if ship.role == super::ships::Role::Control {
                return Err(c.fail(
                    &format!("ship[{i}].nmea"),
                    "(a table)",
                    "a bridge speaks for a receiver or lifeguard; the control ship is every bridge's AIS target",
                ));
            }
            if has_top {
                return Err(c.fail(
                    &format!("ship[{i}].nmea"),
                    "(a table)",
                    &format!("ship `{}` has a bridge of its own, and the top-level [nmea] speaks for it too (its `ship`, by default the first receiver): one bridge a ship; name another ship in [nmea] ship", ship.name),
                ));
            }
            self.validate_nmea(c, n).map_err(|e| in_ship(e, i))?;
            listen.push((format!("ship[{i}].nmea.listen"), n.listen.as_str()));
        }
        for (k, (field, addr)) in listen.iter().enumerate() {
            if let Some((other, _)) = listen[..k].iter().find(|(_, a)| a == addr) {
                return Err(c.fail(
                    field,
                    format!("\"{addr}\""),
                    &format!("{other} listens there already: every bridge has a port of its own"),
                ));
            }
        }
        Ok(())
    }

    fn validate_geo(&self, c: &Checker) -> Result<(), ConfigError> {
        let g = &self.geo;
        c.finite("geo.origin_lat_deg", g.origin_lat_deg)?;
        c.finite("geo.origin_lon_deg", g.origin_lon_deg)?;
        if g.origin_lat_deg.abs() > 85.0 {
            return Err(c.fail(
                "geo.origin_lat_deg",
                g.origin_lat_deg,
                "must be within 85 deg of the equator",
            ));
        }
        if !(-180.0..=180.0).contains(&g.origin_lon_deg) {
            return Err(c.fail(
                "geo.origin_lon_deg",
                g.origin_lon_deg,
                "must be in [-180, 180]",
            ));
        }
        crate::geo::parse_utc(&g.start_utc)
            .map(drop)
            .map_err(|e: String| c.fail("geo.start_utc", format!("\"{}\"", g.start_utc), &e))
    }

    fn validate_nmea(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        let addr = |field: &str, a: &str| {
            a.parse::<std::net::SocketAddr>().map(drop).map_err(|_| {
                c.fail(
                    field,
                    format!("\"{a}\""),
                    "must be IP:PORT, e.g. 127.0.0.1:10110",
                )
            })
        };
        addr("nmea.listen", &n.listen)?;
        for (i, u) in n.udp_to.iter().enumerate() {
            addr(&format!("nmea.udp_to[{i}]"), u)?;
        }
        for (field, t) in [
            ("nmea.talker_gnss", &n.talker_gnss),
            ("nmea.talker_heading", &n.talker_heading),
            ("nmea.talker_steering", &n.talker_steering),
            ("nmea.talker_engine", &n.talker_engine),
            ("nmea.talker_wind", &n.talker_wind),
        ] {
            if t.len() != 2 || !t.bytes().all(|b| b.is_ascii_uppercase()) {
                return Err(c.fail(field, format!("\"{t}\""), "must be two capital letters"));
            }
        }
        let base = f64::from(self.base_rate_hz);
        for (k, hz) in &n.rates_hz {
            let field = format!("nmea.rates_hz.{k}");
            if !NMEA_SENTENCES.iter().any(|(s, _)| s == k) {
                let known: Vec<_> = NMEA_SENTENCES.iter().map(|(s, _)| *s).collect();
                return Err(c.fail(
                    &field,
                    hz,
                    &format!("unknown sentence (known: {})", known.join(", ")),
                ));
            }
            c.non_negative(&field, *hz)?;
            if *hz > base {
                return Err(c.fail(&field, hz, "must not exceed the base rate (base_rate_hz)"));
            }
        }
        if !["gps", "simulator"].contains(&n.gnss_quality.as_str()) {
            return Err(c.fail(
                "nmea.gnss_quality",
                format!("\"{}\"", n.gnss_quality),
                "must be `gps` or `simulator`",
            ));
        }
        self.validate_nmea_identity_and_helm(c, n)
    }

    /// A group's bridge: the ship it speaks for, and room for every ship's MMSI.
    fn validate_nmea_group(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        if !self.ships.is_empty() && n.supply_mmsi as usize + self.ships.len() > 999_999_999 {
            return Err(c.fail(
                "nmea.supply_mmsi",
                n.supply_mmsi,
                "a group's ships take supply_mmsi + 1, + 2, ...: they must have 9 digits too",
            ));
        }
        if let Some(ship) = &n.ship {
            let ok = self
                .ships
                .iter()
                .any(|s| s.name == *ship && s.role != super::ships::Role::Control);
            if !ok {
                return Err(c.fail(
                    "nmea.ship",
                    format!("\"{ship}\""),
                    "must name a receiver or lifeguard of the group's [[ship]] tables",
                ));
            }
        }
        Ok(())
    }

    fn validate_nmea_identity_and_helm(&self, c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
        if !(100_000_000..=999_999_999).contains(&n.supply_mmsi) {
            return Err(c.fail("nmea.supply_mmsi", n.supply_mmsi, "must have 9 digits"));
        }
        self.validate_nmea_group(c, n)?;
        if n.supply_imo > 999_999_999 {
            return Err(c.fail(
                "nmea.supply_imo",
                n.supply_imo,
                "must have at most 9 digits (0: not available)",
            ));
        }
        for (field, t, max) in [
            ("nmea.supply_call_sign", &n.supply_call_sign, 7),
            ("nmea.supply_destination", &n.supply_destination, 20),
        ] {
            let ok = t.len() <= max && t.bytes().all(|b| (0x20..0x60).contains(&b));
            if !ok {
                return Err(c.fail(field, format!("\"{t}\""), &format!("must be at most {max} characters of AIS text (capitals, digits, space and punctuation)")));
            }
        }
        validate_baud(c, n)?;
        let cf = &n.command_from;
        let cf_ok = cf == "server"
            || cf
                .strip_prefix("listen:")
                .is_some_and(|p| p.parse::<u16>().is_ok())
            || cf
                .strip_prefix("udp:")
                .is_some_and(|p| p.parse::<u16>().is_ok())
            || cf
                .strip_prefix("tcp://")
                .is_some_and(|a| a.parse::<std::net::SocketAddr>().is_ok());
        if !cf_ok {
            return Err(c.fail(
                "nmea.command_from",
                format!("\"{cf}\""),
                "must be `server`, `listen:PORT`, `tcp://IP:PORT` or `udp:PORT`",
            ));
        }
        if n.device != "first" && n.device.parse::<std::net::IpAddr>().is_err() {
            return Err(c.fail(
                "nmea.device",
                format!("\"{}\"", n.device),
                "must be `first` or an IP address",
            ));
        }
        c.positive("nmea.silent_after_s", n.silent_after_s)?;
        c.positive("nmea.first_command_within_s", n.first_command_within_s)?;
        if !["hold", "fail", "fallback"].contains(&n.on_silent.as_str()) {
            return Err(c.fail(
                "nmea.on_silent",
                format!("\"{}\"", n.on_silent),
                "must be `hold`, `fail` or `fallback`",
            ));
        }
        if !crate::IN_PROCESS_CONTROLLERS.contains(&n.fallback.as_str()) {
            return Err(c.fail(
                "nmea.fallback",
                format!("\"{}\"", n.fallback),
                "must be a built-in controller (conning-officer, station-keeper, lqg)",
            ));
        }
        c.positive("nmea.full_ahead_kn", n.full_ahead_kn)?;
        if n.client_queue == 0 || n.max_clients == 0 {
            return Err(c.fail(
                "nmea.client_queue",
                n.client_queue,
                "client_queue and max_clients must be at least 1",
            ));
        }
        Ok(())
    }

    fn validate_run(&self, c: &Checker) -> Result<(), ConfigError> {
        c.positive("duration_s", self.duration_s)?;
        if crate::time::Clock::from_rate_hz(self.base_rate_hz).is_none() {
            return Err(c.fail(
                "base_rate_hz",
                self.base_rate_hz,
                "must be a positive rate that divides one second into whole nanoseconds",
            ));
        }
        if self.duration_s > 86_400.0 * 30.0 {
            return Err(c.fail("duration_s", self.duration_s, "must be at most 30 days"));
        }
        if !crate::CONTROLLERS.contains(&self.controller.as_str()) {
            return Err(c.fail(
                "controller",
                format!("\"{}\"", self.controller),
                &format!(
                    "unknown controller (known: {})",
                    crate::CONTROLLERS.join(", ")
                ),
            ));
        }
        Ok(())
    }

    fn validate_ships_and_environment(&self, c: &Checker) -> Result<(), ConfigError> {
        c.finite("supply.course_deg", self.supply.course_deg)?;
        c.positive("supply.speed_kn", self.supply.speed_kn)?;
        c.finite(
            "receiver.start_sep_long_ft",
            self.receiver.start_sep_long_ft,
        )?;
        c.finite("receiver.start_sep_lat_ft", self.receiver.start_sep_lat_ft)?;
        c.positive("receiver.start_speed_kn", self.receiver.start_speed_kn)?;
        c.finite("station.sep_long_ft", self.station.sep_long_ft)?;
        c.finite("station.sep_lat_ft", self.station.sep_lat_ft)?;
        c.non_negative(
            "noise.position_variance_ft2",
            self.noise.position_variance_ft2,
        )?;
        c.non_negative("wind.speed_kn", self.wind.speed_kn)?;
        c.finite("wind.from_deg", self.wind.from_deg)?;
        c.non_negative("sea.speed_kn", self.sea.speed_kn)?;
        c.finite("sea.from_deg", self.sea.from_deg)?;
        c.positive("sea.wavelength_nd", self.sea.wavelength_nd)?;
        c.non_negative("sea.max_force_nd", self.sea.max_force_nd)?;
        c.non_negative("sea.random_variance", self.sea.random_variance)?;
        c.non_negative("current.speed_kn", self.current.speed_kn)?;
        c.finite("current.toward_deg", self.current.toward_deg)?;
        Ok(())
    }

    fn validate_waves(&self, c: &Checker) -> Result<(), ConfigError> {
        let w = &self.waves;
        if let Some(h) = w.significant_height_ft {
            c.non_negative("waves.significant_height_ft", h)?;
            if h > 60.0 {
                return Err(c.fail(
                    "waves.significant_height_ft",
                    h,
                    "must be at most 60 ft (a phenomenal sea, WMO code 9, starts at 46 ft)",
                ));
            }
        }
        if let Some(t) = w.peak_period_s {
            c.positive("waves.peak_period_s", t)?;
            if !(2.0..=30.0).contains(&t) {
                return Err(c.fail(
                    "waves.peak_period_s",
                    t,
                    "must lie between 2 and 30 s (wind seas and swell)",
                ));
            }
        }
        if let Some(d) = w.from_deg {
            c.finite("waves.from_deg", d)?;
        }
        if !(1.0..=10.0).contains(&w.gamma) {
            return Err(c.fail(
                "waves.gamma",
                w.gamma,
                "must lie between 1 (Pierson-Moskowitz) and 10",
            ));
        }
        if !(1..=200).contains(&w.components) {
            return Err(c.fail(
                "waves.components",
                w.components,
                "must lie between 1 and 200",
            ));
        }
        Ok(())
    }

    fn validate_criteria(&self, c: &Checker) -> Result<(), ConfigError> {
        let cr = &self.criteria;
        c.positive("criteria.lat_band_ft", cr.lat_band_ft)?;
        c.positive("criteria.long_band_ft", cr.long_band_ft)?;
        c.positive("criteria.max_rms_lat_err_ft", cr.max_rms_lat_err_ft)?;
        c.non_negative("criteria.approach_margin_ft", cr.approach_margin_ft)?;
        c.positive("criteria.max_time_to_station_s", cr.max_time_to_station_s)?;
        Ok(())
    }

    fn validate_conning_officer(&self, c: &Checker) -> Result<(), ConfigError> {
        let co = &self.conning_officer;
        c.positive("conning_officer.approach_speed_kn", co.approach_speed_kn)?;
        c.positive("conning_officer.slow_within_ft", co.slow_within_ft)?;
        c.non_negative("conning_officer.slow_margin_kn", co.slow_margin_kn)?;
        c.positive("conning_officer.station_lat_tol_ft", co.station_lat_tol_ft)?;
        c.positive("conning_officer.fine_lat_band_ft", co.fine_lat_band_ft)?;
        c.positive("conning_officer.fine_long_band_ft", co.fine_long_band_ft)?;
        if let Some(f) = co.rudder_limit_fraction_psi0 {
            c.positive("conning_officer.rudder_limit_fraction_psi0", f)?;
        }
        if let Some(g) = co.heading_gain {
            c.positive("conning_officer.heading_gain", g)?;
        }
        if let Some(d) = co.yaw_damping_s {
            c.non_negative("conning_officer.yaw_damping_s", d)?;
        }
        if let Some(d) = co.heading_integral_per_s {
            c.non_negative("conning_officer.heading_integral_per_s", d)?;
        }
        c.non_negative(
            "conning_officer.engine_gain_lbf_ft_per_fps",
            co.engine_gain_lbf_ft_per_fps,
        )?;
        c.positive("conning_officer.lane_lookahead_ft", co.lane_lookahead_ft)?;
        c.positive("conning_officer.close_in_ft", co.close_in_ft)?;
        if let Some(v) = co.lane_open_ft {
            c.non_negative("conning_officer.lane_open_ft", v)?;
        }
        c.positive(
            "conning_officer.max_approach_offset_deg",
            co.max_approach_offset_deg,
        )?;
        if co.max_approach_offset_deg > 60.0 {
            return Err(c.fail(
                "conning_officer.max_approach_offset_deg",
                co.max_approach_offset_deg,
                "must be at most 60 deg",
            ));
        }
        self.validate_conning_officer_station(c)
    }

    fn validate_conning_officer_station(&self, c: &Checker) -> Result<(), ConfigError> {
        let co = &self.conning_officer;
        for (name, v) in [
            (
                "conning_officer.station_heading_offset_deg",
                co.station_heading_offset_deg,
            ),
            (
                "conning_officer.station_rudder_limit_deg",
                co.station_rudder_limit_deg,
            ),
            (
                "conning_officer.station_lat_band_ft",
                co.station_lat_band_ft,
            ),
        ] {
            if let Some(v) = v {
                c.positive(name, v)?;
            }
        }
        for (name, v) in [
            (
                "conning_officer.lateral_trim_deg_per_ft_s",
                co.lateral_trim_deg_per_ft_s,
            ),
            (
                "conning_officer.speed_trim_kn_per_ft_s",
                co.speed_trim_kn_per_ft_s,
            ),
        ] {
            if let Some(v) = v {
                c.non_negative(name, v)?;
            }
        }
        c.non_negative("conning_officer.max_trim_deg", co.max_trim_deg)?;
        if let Some(v) = co.lat_damping_deg_per_fps {
            c.non_negative("conning_officer.lat_damping_deg_per_fps", v)?;
        }
        if let Some(v) = co.alongside_excess_kn {
            c.non_negative("conning_officer.alongside_excess_kn", v)?;
        }
        if let Some(v) = co.max_set_allowance_kn {
            c.non_negative("conning_officer.max_set_allowance_kn", v)?;
        }
        if let Some(t) = co.wave_filter_s {
            c.non_negative("conning_officer.wave_filter_s", t)?;
        }
        c.non_negative("conning_officer.max_speed_trim_kn", co.max_speed_trim_kn)?;
        Ok(())
    }

    fn validate_periods_and_network(&self, c: &Checker) -> Result<(), ConfigError> {
        for (name, p) in [
            ("periods.plant", self.periods.plant),
            ("periods.disturbance", self.periods.disturbance),
            ("periods.sensor", self.periods.sensor),
            ("periods.controller", self.periods.controller),
        ] {
            if p == 0 {
                return Err(c.fail(name, p, "must be at least 1 base step"));
            }
        }
        c.positive("network.partition_grace_s", self.network.partition_grace_s)?;
        if self.network.partition_grace_s > 3600.0 {
            return Err(c.fail(
                "network.partition_grace_s",
                self.network.partition_grace_s,
                "must be at most 3600 s",
            ));
        }
        c.positive("checkpoint.every_s", self.checkpoint.every_s)?;
        if self.restart.max_restarts > 100 {
            return Err(c.fail(
                "restart.max_restarts",
                self.restart.max_restarts,
                "must be at most 100",
            ));
        }
        if self.periods.plant != 1 {
            return Err(c.fail(
                "periods.plant",
                self.periods.plant,
                "the plant integrates every base step; its period must be 1",
            ));
        }
        Ok(())
    }
}

/// `[nmea] baud`: a serial line's, at one of the standard speeds.
fn validate_baud(c: &Checker, n: &Nmea) -> Result<(), ConfigError> {
    let Some(b) = n.baud else {
        return Ok(());
    };
    if n.serial.is_none() {
        return Err(c.fail(
            "nmea.baud",
            b.to_string(),
            "is the speed of the serial line: set nmea.serial too",
        ));
    }
    if ![4800, 9600, 19200, 38400, 57600, 115_200].contains(&b) {
        return Err(c.fail(
            "nmea.baud",
            b.to_string(),
            "must be 4800 (IEC 61162-1), 38400 (IEC 61162-2), 9600, 19200, 57600 or 115200",
        ));
    }
    Ok(())
}
