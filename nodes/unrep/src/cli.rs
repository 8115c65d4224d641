//! The command line: every subcommand, its arguments and their help.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use unrep_msgs::Profile;

#[derive(Parser)]
#[command(
    name = "unrep",
    version,
    about = "Co-simulation of a ship's autopilot during underway replenishment (UNREP)",
    long_about = "Co-simulation of a ship's autopilot during underway replenishment (UNREP).\n\n\
The receiving ship closes from 1000 yd astern to a station 130 ft abeam of a supply ship \
and holds it in wind, seas and ship-to-ship suction (Poor 1996, NPS thesis). Plant, \
disturbance, sensor and controller are separate deterministic node models stepped in \
lockstep simulated time.\n\n\
Exit codes: 0 success, 1 the run failed (a node diverged), 2 bad input (the message names \
file, field and value)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub cmd: Cmd,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Print the hydrodynamic derivatives of a hull (HYDROGEN.M and CSGEN.M).
    Derive(DeriveArgs),
    /// Replenishment-course advisor: the rudder a scenario's control ship
    /// needs to hold each course in its wind, sea and current.
    ///
    /// The control ship sails alone (its plant, disturbance and autopilot,
    /// no interaction) for 300 s on each course, every --step-deg; the mean
    /// rudder of the last 100 s against its autopilot's limit. NWP 4-01.4
    /// chooses the replenishment course so that the ships ride easily: it
    /// names the course that needs the least. A scenario whose control
    /// ship is held on its track (thesis-1996) has nothing to advise.
    Advise(AdviseArgs),
    /// Run an UNREP scenario and write summary.json, run.mcap and plots into DIR.
    ///
    /// By default every node (plant, disturbance, sensor, controller, recorder)
    /// runs as its own process and they exchange time-stamped state over zenoh
    /// in lockstep simulated time: peer mode on loopback, no router needed.
    Run(RunArgs),
    /// Continue an interrupted or failed run from its log's last snapshots.
    ///
    /// RUN.mcap is the log of a run stopped by Ctrl-C or SIGTERM, whose
    /// launcher was killed (the log in DIR/.staging-PID/, unfinished: read as
    /// `unrep recover` repairs it) or that failed (a partition past the
    /// grace, a crash). Every node restores its state at the latest step
    /// where every node wrote a snapshot ([checkpoint] every_s) and the log
    /// holds every output before it, and the run goes on over zenoh to the
    /// end of the scenario. The finished run's state_hash and summary are
    /// those of the whole run; DIR/run.mcap holds the resumed part, with
    /// metadata naming the parent log and step (`unrep verify` follows the chain).
    Resume(ResumeArgs),
    /// Run one node of a run as this process (started by `unrep run`, or by hand).
    Node(NodeArgs),
    /// Re-run the scenario a log carries (config, profile, seed) and compare every message.
    ///
    /// Prints `identical` (exit 0) or the first diverging step, topic and field (exit 1).
    Verify(VerifyArgs),
    /// Replay a log with one node live: the logged messages of every other node
    /// are played back onto zenoh in lockstep (the live node cannot tell a replay
    /// from a run) while the live node runs as its own process.
    ///
    /// Replay is open loop: the logged plant, disturbance and sensor do not react
    /// to the live node, so the report measures how differently it would have
    /// ordered, not how the ship would then have moved. Writes DIR/replay.mcap
    /// and DIR/replay.json (per output field of the live node: max and RMS
    /// difference from the log, first step that differs).
    Replay(ReplayArgs),
    /// Write the JSON schema of every message of the contract into DIR (docs/schemas).
    Schemas(SchemasArgs),
    /// Rewrite an unfinished MCAP log (a killed recorder) into a valid one.
    Recover(RecoverArgs),
    /// Run a zenoh router (what zenohd does without plugins), the hub of
    /// distributed runs: nodes on every host connect to it in client mode
    /// (config/zenoh/client.json5). With config/zenoh/secure/router.json5 it
    /// checks TLS certificates, passwords and each node's access rights
    /// (docs/security.md).
    Router(RouterArgs),
    /// Write the credentials of a secured run (docs/security.md): a CA, a
    /// key and certificate for the router and for every process (the node's
    /// name as common name), a random password per process, and the
    /// router's dictionary. Test credentials: regenerate them for each
    /// deployment, and keep DIR private.
    Certs(CertsArgs),
    /// Run a scenario over many seeds with several controllers (in process):
    /// campaign.json, campaign.md and plots in DIR.
    Campaign(CampaignArgs),
    /// UNREP capability analysis (as DP capability plots, DNV-ST-0111): for
    /// every relative wind direction the highest wind speed, with its fully
    /// developed sea, at which the ship reaches station and holds it by the
    /// scenario's [criteria] (time to station, RMS lateral error, closest
    /// approach alongside, no contact).
    ///
    /// Runs in process on every core with a progress bar; bisection over the
    /// wind speed per direction. Writes envelope.json (per direction: speed,
    /// sea state, limiting criterion, every trial), envelope.md and a polar
    /// plot envelope.png into DIR.
    Envelope(EnvelopeArgs),
    /// Design sweep: vary numeric fields of the hull and scenario files over
    /// ranges, re-derive every variant (derivatives, IMO manoeuvring
    /// criteria) and run it with each controller and seed (in process, on
    /// every core, with a progress bar).
    ///
    /// Writes sweep.json, sweep.md and, per varied key, plots of tactical
    /// diameter, RMS lateral error, time to station, RMS rudder rate,
    /// closest approach and the runs meeting the criteria against the key.
    ///
    /// Example: unrep sweep config/scenarios/unrep-full.toml --profile corrected
    ///   --vary 'appendage[kind=rudder].profile_area_ft2=60%..140%:5'
    ///   --controllers conning-officer,lqg --seeds 1-5 --out out/sweep
    Sweep(SweepArgs),
    /// FMI 2.0 co-simulation FMUs of the nodes (docs/fmi.md).
    #[command(subcommand)]
    Fmu(FmuCmd),
    /// Measure what a lockstep step costs against the floor of its shape and against HELICS.
    ///
    /// In one invocation, repeated and interleaved (min / median / max): the
    /// floor (four processes with unrep's coupling over the same zenoh
    /// sessions, and nothing else); the scenario over zenoh with every node
    /// its own process, the recorder and the launcher (us and CPU per step,
    /// deliveries per step, the ratio to the floor, the recorder's messages);
    /// the in-process runner; and HELICS, the same four-federate lockstep,
    /// when `import helics` works in --python.
    Bench(BenchArgs),
    /// One process of `unrep bench`'s floor (started by it).
    #[command(hide = true)]
    BenchFloor(BenchFloorArgs),
    /// Standard maneuvering trials of a hull.
    Maneuver(ManeuverArgs),
    /// Stream a logged run to Foxglove, at X times real time (like `ros2 bag play`).
    Play(PlayArgs),
}

/// Where a process finds the zenoh network (`run`, `node`).
#[derive(Args, Debug, Clone)]
pub struct ZenohArgs {
    /// Zenoh configuration (JSON5): config/zenoh/client.json5 to go through a
    /// router, config/zenoh/peer.json5 for a node started by hand. `{node}` in
    /// the path makes it a per-node template (config/zenoh/secure/{node}.json5):
    /// every process reads its own. Default: peer mode on loopback.
    #[arg(long)]
    pub zenoh: Option<PathBuf>,
    /// Connect to these endpoints instead of the config's (for `run`: the
    /// launcher and every node it spawns), e.g. tcp/192.0.2.10:7447 for a
    /// router on another machine.
    #[arg(long, value_delimiter = ',')]
    pub connect: Vec<String>,
}

/// `unrep derive`.
#[derive(Args, Debug)]
pub struct DeriveArgs {
    /// Hull file, e.g. config/hulls/rds2010.toml; an MMG hull
    /// (config/hulls/kvlcc2.toml) gives its course stability at straight
    /// running instead.
    pub hull: PathBuf,
    /// Model profile: thesis-1996 (the appendix as printed) or corrected.
    #[arg(long, default_value = "thesis-1996")]
    pub profile: Profile,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct AdviseArgs {
    /// Scenario file, e.g. config/scenarios/unrep-group.toml.
    pub scenario: PathBuf,
    /// Model profile (default: the scenario's).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Courses this far apart [deg].
    #[arg(long, default_value_t = 15.0)]
    pub step_deg: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// How a zenoh run is carried out (`run`, `resume`).
#[derive(Args, Debug, Clone)]
pub struct RunControl {
    /// Run id: every key of the run is under unrep/<run-id>/ (default: generated).
    #[arg(long)]
    pub run_id: Option<String>,
    /// Fail when no step completes for this long [s].
    #[arg(long, default_value_t = 5.0)]
    pub step_timeout_s: f64,
    /// Pace simulated time at X times wall time (1.0 for hardware in the loop); summary.json
    /// then reports overruns and max_lateness_ms. Default: as fast as lockstep allows.
    #[arg(long)]
    pub realtime: Option<f64>,
    /// Fail at once when a node's process dies. Default: the launcher holds
    /// simulated time, starts a new process of the node, which restores its
    /// last snapshot and catches up from the other nodes' history, up to
    /// the scenario's [restart] max_restarts (3) per node.
    #[arg(long)]
    pub no_restart: bool,
    /// Print summary.json to stdout instead of the short report.
    #[arg(long)]
    pub json: bool,
}

/// `unrep resume`.
#[derive(Args, Debug)]
pub struct ResumeArgs {
    /// The run.mcap of the run to continue.
    pub log: PathBuf,
    /// Output directory of the resumed run (summary.json, run.mcap, plots).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub net: ZenohArgs,
    #[command(flatten)]
    pub ctl: RunControl,
}

/// `unrep run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scenario file, e.g. config/scenarios/unrep-full.toml (not with --from).
    #[arg(required_unless_present = "from", conflicts_with = "from")]
    pub scenario: Option<PathBuf>,
    /// Closed-loop replay from a logged moment: restore every node from
    /// RUN.mcap's last snapshot at or before --at, re-simulate to --at (checked
    /// identical to the log), then go on closed loop to the end of the
    /// scenario with --controller (default: the logged one). Runs in process;
    /// writes fork.json (per field of every node from --at on: max and RMS
    /// difference to the logged run; both runs' time to station and closest
    /// approach) besides summary.json and the plots.
    #[arg(long, value_name = "RUN.mcap", requires = "at")]
    pub from: Option<PathBuf>,
    /// With --from: the simulated time to fork at [s].
    #[arg(long, requires = "from")]
    pub at: Option<f64>,
    /// Output directory (created if missing; summary and plots appear only when the run succeeded).
    #[arg(long)]
    pub out: PathBuf,
    /// Run every node in this process (the in-process runner; no zenoh;
    /// run.mcap holds every node's outputs and the 3D scene).
    #[arg(long)]
    pub inproc: bool,
    #[command(flatten)]
    pub net: ZenohArgs,
    #[command(flatten)]
    pub ctl: RunControl,
    /// Nodes not to spawn: wait for them to be started by hand (`unrep node NAME --run-id ...`).
    #[arg(long, value_delimiter = ',')]
    pub manual: Vec<String>,
    /// [SHIP=]NAME: the controller of ship SHIP, or without SHIP of every
    /// receiver and lifeguard whose table names none (the two-ship form's
    /// receiving ship). NAME: conning-officer, station-keeper, lqg (the
    /// optimal station keeper, docs/controllers.md), external (the run waits
    /// for a controller process started separately, e.g. nodes/controller-py),
    /// fmu:PATH.fmu (short for --node <ship's controller>=fmu:PATH.fmu), or
    /// nmea[:tcp://IP:PORT|listen:PORT|udp:PORT]: a device steering through the
    /// NMEA 0183 bridge (ROR, HTC, APB, PRC, ETL; docs/hil.md), by default any
    /// client of the bridge's TCP server (the first to command holds the helm).
    /// A device runs in real time: --realtime 1 unless given. Repeatable.
    #[arg(long)]
    pub controller: Vec<String>,
    /// Start the NMEA 0183 / AIS bridge with the run (the scenario's [nmea]
    /// table, or its defaults): own ship's RMC, GGA, VTG, ZDA, HDT, THS, ROT,
    /// RSA, RPM, MWV and the supply ship's AIS on a TCP server (default
    /// 127.0.0.1:10110, or the IP:PORT given) for gpsd, Signal K, ECDIS,
    /// autopilots (docs/hil.md).
    #[arg(long, value_name = "IP:PORT", num_args = 0..=1, default_missing_value = "")]
    pub nmea: Option<String>,
    /// NODE=fmu:PATH.fmu: run an FMI 2.0 co-simulation FMU as that node's
    /// process (plant, disturbance, sensor or controller, or a group ship's
    /// <ship>.<kind>); its variables map to the message fields by name
    /// (docs/fmi.md). Repeatable.
    #[arg(long = "node", value_name = "NODE=fmu:PATH")]
    pub fmu_nodes: Vec<String>,
    /// Override the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's model profile (thesis-1996 or corrected).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Serve the run live to Foxglove (Open connection -> Foxglove WebSocket,
    /// ws://HOST:PORT; default 127.0.0.1:8765): every channel of run.mcap,
    /// with simulated time. Pair with --realtime 1 to watch it as it happens.
    #[arg(long, value_name = "HOST:PORT", num_args = 0..=1, default_missing_value = unrep_recorder::live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

/// `unrep play`.
#[derive(Args, Debug)]
pub struct PlayArgs {
    /// A run.mcap written by `unrep run`.
    pub log: PathBuf,
    /// Where Foxglove connects (ws://HOST:PORT); port 0 picks a free one.
    #[arg(long, value_name = "HOST:PORT", default_value = unrep_recorder::live::DEFAULT_ADDR)]
    pub live: String,
    /// Playback speed: simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Start playing when the first client subscribes (not at once).
    #[arg(long)]
    pub wait: bool,
}

/// `unrep node`.
#[derive(Args, Debug)]
pub struct NodeArgs {
    /// plant, disturbance, sensor, controller, recorder or nmea (the NMEA bridge).
    pub name: String,
    /// The run to join (the launcher prints it, or pass --run-id to `unrep run`).
    #[arg(long)]
    pub run_id: String,
    #[command(flatten)]
    pub net: ZenohArgs,
    /// Recorder only: the MCAP file to write. A recorder restarted into a
    /// run (by the launcher, or a container's restart policy) writes the
    /// next part beside it, FILE.1.mcap, ..., from the first step the
    /// parts lack, and merges them into FILE when it finishes.
    #[arg(long)]
    pub mcap: Option<PathBuf>,
    /// Recorder only: also serve the run live to Foxglove on HOST:PORT.
    #[arg(long, value_name = "HOST:PORT")]
    pub live: Option<String>,
    /// NMEA bridge only: rewrite its counts into FILE every second and at the end.
    #[arg(long, value_name = "FILE")]
    pub stats: Option<PathBuf>,
    /// Run this FMI 2.0 co-simulation FMU as the node (docs/fmi.md).
    #[arg(long, value_name = "PATH.fmu")]
    pub fmu: Option<PathBuf>,
    /// Fault injection for tests: do not publish the outputs of these
    /// steps (they stay in the node's history, so consumers must ask again).
    #[arg(long, value_delimiter = ',', hide = true)]
    pub drop_steps: Vec<u64>,
}

/// `unrep verify`.
#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// A run.mcap written by `unrep run`.
    pub log: PathBuf,
}

/// `unrep replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A run.mcap written by `unrep run`.
    pub log: PathBuf,
    /// The live node, any ship's, optionally with a controller:
    /// `controller=station-keeper`, `sensor`, `port.controller=lqg`, `starboard.plant`.
    #[arg(long)]
    pub live: String,
    /// Directory for replay.mcap, replay.json and the live node's log (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Fail when the live node gives no output for this long [s].
    #[arg(long, default_value_t = 5.0)]
    pub step_timeout_s: f64,
}

/// `unrep schemas`.
#[derive(Args, Debug)]
pub struct SchemasArgs {
    /// Directory to write them into.
    #[arg(long, default_value = "docs/schemas")]
    pub out: PathBuf,
}

/// `unrep recover`.
#[derive(Args, Debug)]
pub struct RecoverArgs {
    /// The unfinished log.
    pub input: PathBuf,
    /// Where to write the valid one.
    pub output: PathBuf,
}

/// `unrep router`.
#[derive(Args, Debug)]
pub struct RouterArgs {
    /// Router configuration (JSON5), e.g. config/zenoh/router.json5. Default:
    /// listen on tcp/127.0.0.1:7447, multicast scouting off.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Endpoints to listen on, replacing the config's (e.g. tcp/0.0.0.0:7447).
    #[arg(long, value_delimiter = ',')]
    pub listen: Vec<String>,
}

/// `unrep certs`.
#[derive(Args, Debug)]
pub struct CertsArgs {
    /// Where to write them; config/zenoh/secure/*.json5 read them from here.
    #[arg(long, default_value = "config/zenoh/secure/certs")]
    pub out: PathBuf,
    /// Names clients use to reach the router (DNS names or IP addresses).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "localhost,127.0.0.1,router"
    )]
    pub san: Vec<String>,
    /// Processes to give credentials (default: every node and the launcher).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "launcher,plant,disturbance,sensor,controller,recorder"
    )]
    pub names: Vec<String>,
}

/// `unrep campaign`.
#[derive(Args, Debug)]
pub struct CampaignArgs {
    /// Scenario file, e.g. config/scenarios/unrep-full.toml.
    pub scenario: PathBuf,
    /// Controllers to compare.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "conning-officer,station-keeper"
    )]
    pub controllers: Vec<String>,
    /// Seeds: a range and/or a list, e.g. 1-10 or 1,4,9.
    #[arg(long, default_value = "1-10")]
    pub seeds: String,
    /// Model profile (default: the scenario's).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Directory for campaign.json, campaign.md and the plots (created).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub sharding: Sharding,
}

/// `unrep fmu`.
#[derive(Subcommand, Debug)]
pub enum FmuCmd {
    /// Write FMI 2.0 co-simulation FMUs of the nodes of SCENARIO (one per
    /// node: unrep_plant.fmu, ...), and with `all` the OSP system structure
    /// (OspSystemStructure.xml) that connects them as a run does, so that
    /// libcosim (cosim-cli, libcosimpy) or FMPy runs the UNREP with no unrep
    /// process. Inputs and outputs are the message fields, named as in the
    /// contract; the fixed step is the node's period; FMU state get, set
    /// and serialisation carry the node's snapshot.
    Export(FmuExportArgs),
}

/// `unrep fmu export`.
#[derive(Args, Debug)]
pub struct FmuExportArgs {
    /// plant, disturbance, sensor, controller, or all.
    pub node: String,
    /// The scenario whose nodes the FMUs are (hull, supply hull, profile,
    /// seed and controller go into each FMU's resources).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Model profile (default: the scenario's).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// [SHIP=]NAME: a ship's controller (default: the scenario's):
    /// conning-officer, station-keeper or lqg. Repeatable.
    #[arg(long)]
    pub controller: Vec<String>,
    /// Directory for the FMUs (created).
    #[arg(long)]
    pub out: PathBuf,
}

/// `unrep sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Scenario file; its hull file is the one varied.
    pub scenario: PathBuf,
    /// KEY=A..B[:N]: N values from A to B, ends included (N = 5 unless
    /// given); A% and B% scale the field's own value. KEY is a numeric
    /// field of the hull or scenario file as the file spells it, with an
    /// optional hull. or scenario. prefix: rudder.max_rate_deg_s,
    /// principal.yaw_gyradius_fraction_l, station.sep_lat_ft,
    /// wind.speed_kn. Arrays of tables take a selector: appendage[0].x_ft,
    /// appendage[*].height_ft, appendage[kind=rudder].profile_area_ft2.
    /// Repeat --vary for a grid (every combination).
    #[arg(long, required = true)]
    pub vary: Vec<String>,
    /// Controllers to run on each variant.
    #[arg(long, value_delimiter = ',', default_value = "conning-officer")]
    pub controllers: Vec<String>,
    /// Seeds: a range and/or a list, e.g. 1-5 or 1,4,9.
    #[arg(long, default_value = "1-3")]
    pub seeds: String,
    /// Model profile (default: the scenario's).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// Directory for sweep.json, sweep.md and the plots (created).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub sharding: Sharding,
}

/// How a campaign, sweep or envelope is split over a job array.
#[derive(Args, Debug)]
pub struct Sharding {
    /// Shard of a job array (docs/cluster.md): K/N (K from 0), `slurm`
    /// (the task's place in its array: `--array=1-5` or `--array=0-6:2`),
    /// `slurm/N` (shard SLURM_ARRAY_TASK_ID of N: `--array=0-4`, and
    /// `--array=2` re-runs shard 2 alone) or `k8s/N` (a Kubernetes Indexed
    /// Job's JOB_COMPLETION_INDEX). Computes every Nth work item from the
    /// Kth and writes OUT/KIND.part-K-of-N.json.
    #[arg(long, value_name = "K/N|slurm|slurm/N|k8s/N", conflicts_with = "merge")]
    pub shard: Option<String>,
    /// Assemble the parts in OUT (the same command's shards) into the
    /// results one unsharded run writes; a missing, duplicate, edited or
    /// foreign part is exit 2, naming it.
    #[arg(long)]
    pub merge: bool,
    /// With --merge: wait up to this long [s] for parts still missing
    /// (checking every 5 s) instead of failing at once; for a merge started
    /// beside its shards (a Kubernetes Job, a scheduler without
    /// dependencies). Any other fault of a part is exit 2 at once.
    #[arg(long, value_name = "S", requires = "merge")]
    pub merge_wait_s: Option<f64>,
}

/// `unrep envelope`.
#[derive(Args, Debug)]
pub struct EnvelopeArgs {
    /// The scenario whose wind is varied, with a fully developed sea from the wind's
    /// direction; everything else (speed, station, start, current, criteria) is kept.
    pub scenario: PathBuf,
    /// Controller: conning-officer, station-keeper or lqg (default: the scenario's).
    #[arg(long)]
    pub controller: Option<String>,
    /// Model profile (default: the scenario's).
    #[arg(long)]
    pub profile: Option<Profile>,
    /// First seed (default: the scenario's); `--seeds` overrides.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Directory for envelope.json, envelope.md and envelope.png (created).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub sharding: Sharding,
    /// Step between directions [deg]; must divide 360.
    #[arg(long, default_value_t = 15.0)]
    pub step_deg: f64,
    /// Highest wind speed tried [kn].
    #[arg(long, default_value_t = 60.0)]
    pub max_kn: f64,
    /// Bisection tolerance [kn].
    #[arg(long, default_value_t = 0.5)]
    pub tol_kn: f64,
    /// Seeds of every speed's runs (a range and/or a list, e.g. 1-3 or 1,4,9); a speed
    /// holds when more than half of them hold. Default: 3 seeds from the scenario's.
    #[arg(long)]
    pub seeds: Option<String>,
}

/// `unrep bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Lockstep steps per run (18000 = the 900 s scenario at 20 Hz).
    #[arg(long, default_value_t = 18_000)]
    pub steps: u64,
    /// Repetitions.
    #[arg(long, default_value_t = 3)]
    pub reps: usize,
    /// Steps of each HELICS run (it is slower; its figure is per step).
    #[arg(long, default_value_t = 2000)]
    pub helics_steps: u64,
    /// The Python that runs the HELICS peer (`pip install helics` there).
    #[arg(long, default_value = "python3")]
    pub python: PathBuf,
    /// Leave HELICS out.
    #[arg(long)]
    pub no_helics: bool,
    /// Scenario to run.
    #[arg(long, default_value = "config/scenarios/unrep-full.toml")]
    pub scenario: PathBuf,
    /// How the processes on this host reach each other: tcp (loopback, the
    /// default of every run) or unixsock (unix domain sockets; measured in
    /// docs/performance.md).
    #[arg(long, default_value = "tcp")]
    pub transport: String,
}

/// `unrep bench-floor`.
#[derive(Args, Debug)]
pub struct BenchFloorArgs {
    #[arg(long)]
    pub role: String,
    #[arg(long)]
    pub steps: u64,
    #[arg(long)]
    pub run_id: String,
    #[arg(long)]
    pub zenoh: PathBuf,
}

/// `unrep maneuver`.
#[derive(Args, Debug)]
pub struct ManeuverArgs {
    #[command(subcommand)]
    pub trial: Trial,
}

/// A standard maneuvering trial.
#[derive(Subcommand, Debug)]
pub enum Trial {
    /// Turning circle: advance, transfer, tactical and steady turning diameter.
    Turning {
        hull: PathBuf,
        /// Rudder angle [deg]; positive turns to starboard, negative
        /// (`--rudder-deg=-35`) to port.
        #[arg(long, default_value_t = 35.0, allow_negative_numbers = true)]
        rudder_deg: f64,
        /// Approach speed [kn]; default 14 kn, or an MMG hull's approach speed.
        #[arg(long)]
        speed_kn: Option<f64>,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Write turning.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Zig-zag test: first and second overshoot angles.
    Zigzag {
        hull: PathBuf,
        /// Rudder angle and heading change of the zig-zag [deg] (10 for
        /// 10/10): positive to starboard first, negative to port first.
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        angle_deg: f64,
        /// Approach speed [kn]; default 14 kn, or an MMG hull's approach speed.
        #[arg(long)]
        speed_kn: Option<f64>,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        #[arg(long)]
        json: bool,
        /// Write zigzag.png into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Every IMO MSC.137(76) criterion the model can evaluate, with value, limit, margin, verdict.
    Imo {
        hull: PathBuf,
        /// Test speed [kn]; default 14 kn, or an MMG hull's approach speed.
        #[arg(long)]
        speed_kn: Option<f64>,
        #[arg(long, default_value = "thesis-1996")]
        profile: Profile,
        #[arg(long)]
        json: bool,
        /// Write turning.png and zigzag plots into this directory.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}
