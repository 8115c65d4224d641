//! `unrep campaign`: one scenario over many seeds and several controllers,
//! in process; a table (JSON and Markdown) and a plot of the results.

use crate::plots::{self, Chart, Series};
use serde::Serialize;
use std::path::Path;
use unrep_msgs::ResolvedScenario;

/// One run of a campaign.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct CampaignRun {
    pub controller: String,
    pub seed: u64,
    pub time_to_station_s: Option<f64>,
    pub rms_lat_err_ft: f64,
    pub rms_long_err_ft: f64,
    pub min_lat_sep_alongside_ft: Option<f64>,
    pub max_rudder_deg: f64,
    pub rms_rudder_rate_deg_s: f64,
    /// The figures above are the run's worst receiver's (the latest time
    /// to station, the largest RMS errors and rudder, the closest approach
    /// alongside: a two-ship run's receiver's); each ship's are here.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ships: Vec<CampaignShip>,
    /// The closest clearance between any two hulls [ft].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_pair_clearance_ft: Option<f64>,
}

impl CampaignRun {
    /// The run of `controller` and `seed` whose figures are `m`.
    fn of(controller: &str, seed: u64, m: &unrep_sim::Metrics) -> CampaignRun {
        CampaignRun {
            controller: controller.to_string(),
            seed,
            time_to_station_s: m.time_to_station_s,
            rms_lat_err_ft: m.rms_lat_err_ft,
            rms_long_err_ft: m.rms_long_err_ft,
            min_lat_sep_alongside_ft: m.min_lat_sep_alongside_ft,
            max_rudder_deg: m.max_rudder_deg,
            rms_rudder_rate_deg_s: m.rms_rudder_rate_deg_s,
            ships: vec![],
            min_pair_clearance_ft: None,
        }
    }
}

/// One ship's figures in a group campaign's run.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct CampaignShip {
    pub name: String,
    pub time_to_station_s: Option<f64>,
    pub rms_lat_err_ft: f64,
    pub min_lat_sep_alongside_ft: Option<f64>,
}

/// The run of `s` with `controller` for every receiver and lifeguard
/// whose table names none, and `seed`: its campaign figures.
fn one_run(s: &ResolvedScenario, controller: &str, seed: u64) -> anyhow::Result<CampaignRun> {
    let mut r = s.with_controller(controller);
    r.scenario.seed = seed;
    let rec = unrep_sim::run_inproc(&r)?;
    let m = rec.metrics.clone();
    Ok(CampaignRun {
        ships: rec
            .ships
            .iter()
            .filter_map(|x| {
                x.station.as_ref().map(|m| CampaignShip {
                    name: x.name.clone(),
                    time_to_station_s: m.time_to_station_s,
                    rms_lat_err_ft: m.rms_lat_err_ft,
                    min_lat_sep_alongside_ft: m.min_lat_sep_alongside_ft,
                })
            })
            .collect(),
        min_pair_clearance_ft: rec
            .pairs
            .iter()
            .map(|p| p.min_clearance_ft)
            .reduce(f64::min),
        ..CampaignRun::of(controller, seed, &m)
    })
}

/// Per-controller aggregates.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignRow {
    pub controller: String,
    pub runs: usize,
    pub reached: usize,
    pub time_to_station_s_mean: f64,
    pub time_to_station_s_max: f64,
    pub rms_lat_err_ft_mean: f64,
    pub rms_lat_err_ft_max: f64,
    pub rms_long_err_ft_mean: f64,
    pub rms_rudder_rate_deg_s_mean: f64,
    pub min_lat_sep_alongside_ft_min: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Campaign {
    pub scenario: String,
    pub profile: String,
    pub seeds: Vec<u64>,
    pub rows: Vec<CampaignRow>,
    pub runs: Vec<CampaignRun>,
}

/// The work of a campaign, in order: every (controller, seed).
pub fn pairs(controllers: &[String], seeds: &[u64]) -> Vec<(String, u64)> {
    controllers
        .iter()
        .flat_map(|c| seeds.iter().map(move |&seed| (c.clone(), seed)))
        .collect()
}

/// The runs of work items `which` of `pairs` (in parallel, on every core), in that order.
pub fn run_items(
    s: &ResolvedScenario,
    pairs: &[(String, u64)],
    which: &[usize],
) -> anyhow::Result<Vec<CampaignRun>> {
    use rayon::prelude::*;
    which
        .par_iter()
        .map(|&i| {
            let (c, seed) = &pairs[i];
            one_run(s, c, *seed)
        })
        .collect()
}

/// Runs `s` with each controller and seed (in parallel, on every core).
pub fn run(
    s: &ResolvedScenario,
    controllers: &[String],
    seeds: &[u64],
) -> anyhow::Result<Campaign> {
    let pairs = pairs(controllers, seeds);
    let all: Vec<usize> = (0..pairs.len()).collect();
    Ok(assemble(s, controllers, seeds, run_items(s, &pairs, &all)?))
}

/// The campaign of every run, in (controller, seed) order.
pub fn assemble(
    s: &ResolvedScenario,
    controllers: &[String],
    seeds: &[u64],
    runs: Vec<CampaignRun>,
) -> Campaign {
    let rows = controllers
        .iter()
        .map(|c| {
            let rs: Vec<&CampaignRun> = runs.iter().filter(|r| &r.controller == c).collect();
            let n = rs.len() as f64;
            let times: Vec<f64> = rs.iter().filter_map(|r| r.time_to_station_s).collect();
            CampaignRow {
                controller: c.clone(),
                runs: rs.len(),
                reached: times.len(),
                time_to_station_s_mean: times.iter().sum::<f64>() / times.len().max(1) as f64,
                time_to_station_s_max: times.iter().copied().fold(f64::NAN, f64::max),
                rms_lat_err_ft_mean: rs.iter().map(|r| r.rms_lat_err_ft).sum::<f64>() / n,
                rms_lat_err_ft_max: rs.iter().map(|r| r.rms_lat_err_ft).fold(f64::NAN, f64::max),
                rms_long_err_ft_mean: rs.iter().map(|r| r.rms_long_err_ft).sum::<f64>() / n,
                rms_rudder_rate_deg_s_mean: rs.iter().map(|r| r.rms_rudder_rate_deg_s).sum::<f64>()
                    / n,
                min_lat_sep_alongside_ft_min: rs
                    .iter()
                    .filter_map(|r| r.min_lat_sep_alongside_ft)
                    .fold(f64::NAN, f64::min),
            }
        })
        .collect();
    Campaign {
        scenario: s.scenario.name.clone(),
        profile: s.profile().to_string(),
        seeds: seeds.to_vec(),
        rows,
        runs,
    }
}

impl Campaign {
    /// A Markdown table of the aggregates.
    pub fn markdown(&self) -> String {
        let mut t = format!(
            "{} ({}), seeds {:?}\n\n| controller | reached | time to station mean / max [s] | rms lateral mean / max [ft] | rms longitudinal mean [ft] | rms rudder rate mean [deg/s] | closest lateral alongside [ft] |\n|---|---|---|---|---|---|---|\n",
            self.scenario, self.profile, self.seeds
        );
        for r in &self.rows {
            t += &format!(
                "| {} | {}/{} | {:.1} / {:.1} | {:.3} / {:.3} | {:.3} | {:.3} | {:.1} |\n",
                r.controller,
                r.reached,
                r.runs,
                r.time_to_station_s_mean,
                r.time_to_station_s_max,
                r.rms_lat_err_ft_mean,
                r.rms_lat_err_ft_max,
                r.rms_long_err_ft_mean,
                r.rms_rudder_rate_deg_s_mean,
                r.min_lat_sep_alongside_ft_min
            );
        }
        t
    }

    /// RMS lateral error and time to station per seed, one line per controller.
    pub fn plot(&self, dir: &Path) -> anyhow::Result<()> {
        let colors = [plots::BLUE_, plots::ORANGE_, plots::GREEN_, plots::RED_];
        let per = |f: &dyn Fn(&CampaignRun) -> f64| -> Vec<Series<'_>> {
            self.rows
                .iter()
                .enumerate()
                .map(|(i, row)| Series {
                    label: row.controller.as_str(),
                    points: self
                        .runs
                        .iter()
                        .filter(|r| r.controller == row.controller)
                        .map(|r| (r.seed as f64, f(r)))
                        .collect(),
                    color: colors[i % colors.len()],
                })
                .collect()
        };
        // (file, title, axis label, figure of a run)
        type Figure<'a> = (&'a str, &'a str, &'a str, &'a dyn Fn(&CampaignRun) -> f64);
        let charts: [Figure; 3] = [
            (
                "campaign-rms-lateral.png",
                "RMS lateral error, last 200 s",
                "RMS lateral error [ft]",
                &|r| r.rms_lat_err_ft,
            ),
            (
                "campaign-time-to-station.png",
                "time to station",
                "time to station [s]",
                &|r| r.time_to_station_s.unwrap_or(f64::NAN),
            ),
            (
                "campaign-rudder-rate.png",
                "RMS rudder rate, last 200 s",
                "RMS rudder rate [deg/s]",
                &|r| r.rms_rudder_rate_deg_s,
            ),
        ];
        for (file, what, y_label, f) in charts {
            let title = format!("{} ({}): {what}", self.scenario, self.profile);
            plots::draw(
                &dir.join(file),
                &Chart {
                    title: &title,
                    x_label: "seed",
                    y_label,
                    series: per(f),
                    hlines: vec![],
                    equal_aspect: false,
                },
                900,
                500,
            )?;
        }
        Ok(())
    }
}

/// Parses `1-10` or `1,2,5` into seeds.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut out = vec![];
    for part in text.split(',') {
        let part = part.trim();
        if let Some((a, b)) = part.split_once('-') {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| format!("bad seed `{a}`"))?,
                b.trim().parse().map_err(|_| format!("bad seed `{b}`"))?,
            );
            if a > b {
                return Err(format!("empty seed range `{part}`"));
            }
            out.extend(a..=b);
        } else {
            out.push(part.parse().map_err(|_| format!("bad seed `{part}`"))?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn seeds_parse_as_ranges_and_lists() {
        assert_eq!(super::parse_seeds("1-3,7").unwrap(), vec![1, 2, 3, 7]);
        assert!(super::parse_seeds("3-1").is_err());
        assert!(super::parse_seeds("x").is_err());
    }
}
