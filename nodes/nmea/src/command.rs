//! Sentences that command the ship (docs/hil.md, "Commands"): ROR (rudder
//! order), HTC (heading / track control command: modes R, S, H, T), APB
//! (heading to steer from a plotter), PRC (propulsion remote control) and
//! ETL (engine telegraph). Field layouts: IEC 61162-1 as summarised in
//! shared/notes/nmea-hil.md section 3 (Furuno FMD-3100/3200, VR-3000
//! manuals; Java Marine API's HTC parser; NMEA Revealed for APB).

use crate::frame::{Parsed, Reject};
use serde::{Deserialize, Serialize};

/// An order a device gave, in the simulator's conventions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "order")]
pub enum Order {
    /// Rudder angle ordered [deg], positive = port turn (the simulator's sign).
    Rudder { rudder_cmd_deg: f64 },
    /// Heading to steer [deg true]; the simulator's helm holds it. `mode`:
    /// the HTC steering mode letter (S, H, T) or `A` for APB.
    Heading { heading_deg: f64, mode: char },
    /// Engine: the speed the order stands for at steady running [kn], or
    /// the shaft speed ordered [rev/s].
    Engine {
        speed_kn: Option<f64>,
        shaft_rps: Option<f64>,
    },
}

/// Sentences that command the ship.
pub const COMMANDS: [&str; 5] = ["ROR", "HTC", "APB", "PRC", "ETL"];

/// Well-formed sentences that are not commands and are ignored without
/// complaint: what this bridge sends (a device or Signal K may echo it) and
/// the navigation sentences a plotter sends beside APB.
pub const IGNORED: [&str; 24] = [
    "RMC", "GGA", "VTG", "ZDA", "HDT", "THS", "ROT", "RSA", "RPM", "MWV", "HTD", "VDM", "VDO",
    "RMB", "XTE", "BOD", "BWC", "BWR", "WPL", "RTE", "HDG", "HDM", "VHW", "GLL",
];

type Bad = (Reject, String);

fn num(p: &Parsed, i: usize, what: &str, lo: f64, hi: f64) -> Result<f64, Bad> {
    let f = p.field(i);
    let v: f64 = f.parse().map_err(|_| {
        (
            Reject::OutOfRange,
            format!("{} field {} ({what}) `{f}` is not a number", p.kind, i + 1),
        )
    })?;
    if !(v.is_finite() && (lo..=hi).contains(&v)) {
        return Err((
            Reject::OutOfRange,
            format!(
                "{} field {} ({what}) {v} is outside [{lo}, {hi}]",
                p.kind,
                i + 1
            ),
        ));
    }
    Ok(v)
}

fn unapplicable(p: &Parsed, why: &str) -> Bad {
    (Reject::Unapplicable, format!("{}: {why}", p.kind))
}

fn status_a(p: &Parsed, i: usize, what: &str) -> Result<(), Bad> {
    match p.field(i) {
        "A" => Ok(()),
        s => Err(unapplicable(
            p,
            &format!("{what} status `{s}` is not A (valid)"),
        )),
    }
}

/// The order a well-framed sentence carries: `Ok(None)` for a sentence that
/// is not a command ([`IGNORED`]); an error for one this bridge does not
/// know, or whose fields are missing, out of range or not applicable.
/// `full_ahead_kn`: the speed of a full-ahead engine order.
pub fn order_of(p: &Parsed, full_ahead_kn: f64) -> Result<Option<Order>, Bad> {
    let o = match p.kind {
        // ROR: stbd (or single) order (- = port), status, port order, status, source.
        "ROR" => {
            status_a(p, 1, "rudder order")?;
            let deg = num(p, 0, "rudder order", -90.0, 90.0)?;
            Order::Rudder {
                rudder_cmd_deg: -deg,
            }
        }
        "HTC" => return htc(p),
        // APB field 13: heading to steer, 14: its reference.
        "APB" => {
            status_a(p, 0, "data")?;
            status_a(p, 1, "cycle lock")?;
            if p.field(13) != "T" {
                return Err(unapplicable(
                    p,
                    "heading to steer is not true (T); the simulator has no magnetic variation",
                ));
            }
            Order::Heading {
                heading_deg: num(p, 12, "heading to steer", 0.0, 360.0)?,
                mode: 'A',
            }
        }
        "PRC" | "ETL" => engine(p, full_ahead_kn)?,
        k if IGNORED.contains(&k) => return Ok(None),
        k => {
            return Err((
                Reject::Unknown,
                format!("sentence {k} is not known to the bridge"),
            ))
        }
    };
    Ok(Some(o))
}

/// PRC (propulsion remote control) and ETL (engine telegraph) as engine orders.
fn engine(p: &Parsed, full_ahead_kn: f64) -> Result<Order, Bad> {
    Ok(match p.kind {
        // PRC: lever demand %, status, rpm demand, P (%) or R (rpm), pitch..., location, engine.
        "PRC" => {
            let lever = (p.field(1) == "A").then(|| num(p, 0, "lever demand", -100.0, 100.0));
            let (speed_kn, shaft_rps) = match (lever, p.field(3)) {
                (Some(l), _) => (Some(l? / 100.0 * full_ahead_kn), None),
                (None, "R") => (None, Some(num(p, 2, "rpm demand", -1000.0, 1000.0)? / 60.0)),
                (None, "P") => (
                    Some(num(p, 2, "rpm demand", -100.0, 100.0)? / 100.0 * full_ahead_kn),
                    None,
                ),
                _ => {
                    return Err(unapplicable(
                        p,
                        "neither the lever (A) nor the rpm demand (P or R) is valid",
                    ))
                }
            };
            if speed_kn.is_some_and(|s| s < 0.0) || shaft_rps.is_some_and(|n| n < 0.0) {
                return Err(unapplicable(
                    p,
                    "astern orders are not modelled (the engine model runs ahead only)",
                ));
            }
            Order::Engine {
                speed_kn,
                shaft_rps,
            }
        }
        // ETL: time, O (order) or A (answer-back), telegraph position, sub-telegraph, location, engine.
        "ETL" => {
            if p.field(1) != "O" {
                return Err(unapplicable(
                    p,
                    "only telegraph orders (O) are applied, not answer-backs",
                ));
            }
            let pos = num(p, 2, "telegraph position", 0.0, 15.0)?;
            let speed = match pos as u32 {
                0 => 0.0,
                n @ 1..=5 => f64::from(n) / 5.0 * full_ahead_kn,
                11..=15 => return Err(unapplicable(p, "astern orders are not modelled")),
                _ => {
                    return Err((
                        Reject::OutOfRange,
                        format!("ETL telegraph position {pos} is not 00-05 or 11-15"),
                    ))
                }
            };
            Order::Engine {
                speed_kn: Some(speed),
                shaft_rps: None,
            }
        }
        _ => unreachable!("engine() takes PRC and ETL"),
    })
}

/// HTC: override, commanded rudder angle, L/R, steering mode, turn mode,
/// rudder limit, off-heading limit, radius, rate of turn, heading to steer,
/// off-track limit, commanded track, heading reference (T/M).
fn htc(p: &Parsed) -> Result<Option<Order>, Bad> {
    let mode = p.field(3);
    let o = match mode {
        "R" => {
            let deg = num(p, 1, "commanded rudder angle", 0.0, 90.0)?;
            let sign = match p.field(2) {
                "L" => 1.0,
                "R" => -1.0,
                d => {
                    return Err((
                        Reject::OutOfRange,
                        format!("HTC rudder direction `{d}` is not L or R"),
                    ))
                }
            };
            Order::Rudder {
                rudder_cmd_deg: sign * deg,
            }
        }
        "S" | "H" | "T" => {
            if p.field(12) != "T" {
                return Err(unapplicable(p, "heading reference is not true (T)"));
            }
            let (i, what) = if mode == "T" {
                (11, "commanded track")
            } else {
                (9, "heading to steer")
            };
            Order::Heading {
                heading_deg: num(p, i, what, 0.0, 360.0)?,
                mode: mode.chars().next().unwrap_or('H'),
            }
        }
        "M" => {
            return Err(unapplicable(
                p,
                "manual steering mode hands no order to the simulator",
            ))
        }
        m => {
            return Err((
                Reject::OutOfRange,
                format!("HTC steering mode `{m}` is not M, S, H, T or R"),
            ))
        }
    };
    Ok(Some(o))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::parse;

    fn order(line: &str) -> Result<Option<Order>, Bad> {
        order_of(&parse(line.as_bytes()).unwrap(), 25.0)
    }

    #[test]
    fn sentences_pynmeagps_and_signal_k_wrote() {
        // pynmeagps 1.1.8 generated these two (shared/notes/nmea-hil.md section 3).
        assert_eq!(
            order("$IIROR,-5.0,A,,V,B*30").unwrap(),
            Some(Order::Rudder {
                rudder_cmd_deg: 5.0
            }),
            "5 deg to port is the simulator's +5"
        );
        assert_eq!(
            order("$IIHTC,V,,,H,N,30.0,,,,92.5,,,T,C*15").unwrap(),
            Some(Order::Heading {
                heading_deg: 92.5,
                mode: 'H'
            })
        );
        // Signal K 2.23's sk-to-nmea0183 plugin wrote this APB.
        assert_eq!(
            order("$IIAPB,A,A,0.000,R,N,V,V,76,T,,76,T,76,T*34").unwrap(),
            Some(Order::Heading {
                heading_deg: 76.0,
                mode: 'A'
            })
        );
    }

    #[test]
    fn engine_orders_and_what_cannot_be_applied() {
        let prc = |body: &str| order(&crate::frame::frame('$', body));
        assert_eq!(
            prc("IIPRC,80.0,A,,V,,V,B,0").unwrap(),
            Some(Order::Engine {
                speed_kn: Some(20.0),
                shaft_rps: None
            })
        );
        assert_eq!(
            prc("IIPRC,,V,120.0,R,,V,B,0").unwrap(),
            Some(Order::Engine {
                speed_kn: None,
                shaft_rps: Some(2.0)
            })
        );
        assert_eq!(
            prc("IIPRC,-50,A,,V,,V,B,0").unwrap_err().0,
            Reject::Unapplicable
        );
        assert_eq!(
            prc("IIPRC,150,A,,V,,V,B,0").unwrap_err().0,
            Reject::OutOfRange
        );
        assert_eq!(prc("IIROR,abc,A,,V,B").unwrap_err().0, Reject::OutOfRange);
        assert_eq!(prc("IIROR,5,V,,V,B").unwrap_err().0, Reject::Unapplicable);
        assert_eq!(
            prc("IIETL,120000.00,O,03,,B,0").unwrap(),
            Some(Order::Engine {
                speed_kn: Some(15.0),
                shaft_rps: None
            })
        );
        assert_eq!(
            prc("IIETL,120000.00,O,12,,B,0").unwrap_err().0,
            Reject::Unapplicable
        );
        assert_eq!(
            prc("IIHTC,V,10,R,R,N,30,,,,,,,T").unwrap(),
            Some(Order::Rudder {
                rudder_cmd_deg: -10.0
            })
        );
        assert_eq!(
            prc("IIHTC,V,,,H,N,30,,,,90,,,M").unwrap_err().0,
            Reject::Unapplicable
        );
        assert_eq!(prc("GPRMC,,V,,,,,,,,,,N").unwrap(), None);
        assert_eq!(prc("XXFOO,1,2").unwrap_err().0, Reject::Unknown);
    }
}
