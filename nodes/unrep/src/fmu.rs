//! `unrep fmu export`: the nodes of a run as FMI 2.0 co-simulation FMUs,
//! and the OSP system structure that connects them as the lockstep data
//! flow does (docs/fmi.md).
//!
//! Each FMU is a zip of `modelDescription.xml`, `binaries/linux64/
//! unrep_<node>.so` (the unrep-fmu library, the same for every node) and
//! `resources/fmu.json` (the node, the GUID and the resolved scenario with
//! both hulls). The GUID is a digest of the model description's content,
//! so a changed scenario is a new model.

use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};
use unrep_fmu::core::{variables, Causality, Variable};
use unrep_msgs::ResolvedScenario;

/// The unit of a field, from its name's suffix (docs/protocol.md naming).
pub fn unit_of(field: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 10] = [
        ("_rad_s", "rad/s"),
        ("_lbf_ft", "lbf.ft"),
        ("_deg_s", "deg/s"),
        ("_fps", "ft/s"),
        ("_rps", "rev/s"),
        ("_ft", "ft"),
        ("_deg", "deg"),
        ("_rad", "rad"),
        ("_nd", "1"),
        ("_kn", "kn"),
    ];
    SUFFIXES
        .iter()
        .find(|(s, _)| field.ends_with(s))
        .map(|(_, u)| *u)
}

/// The doc comment of each field of each message, from its JSON schema.
fn descriptions() -> serde_json::Value {
    serde_json::json!({
        "plant": schemars::schema_for!(unrep_msgs::ShipState),
        "disturbance": schemars::schema_for!(unrep_msgs::Disturbance),
        "sensor": schemars::schema_for!(unrep_msgs::Measurement),
        "controller": schemars::schema_for!(unrep_msgs::Command),
    })
}

fn description(d: &serde_json::Value, v: &Variable) -> String {
    if v.field == "phase" {
        return "guidance phase: 0 approach, 1 station keeping".into();
    }
    let text = d[v.node]["properties"][v.field]["description"]
        .as_str()
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    match v.causality {
        Causality::Output => text,
        Causality::Input => format!("from the {} node: {text}", v.node),
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The FMU's model identifier (and library name): `unrep_plant`, or for a
/// ship's node `unrep_oiler_plant` (a C identifier).
pub fn model_identifier(node: &str) -> String {
    format!("unrep_{}", simulator(node))
}

/// The node's simulator name in the OSP system structure: its name, with
/// what is not a letter or digit an underscore (`oiler_plant`).
pub fn simulator(node: &str) -> String {
    node.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// modelDescription.xml of `node` for `s`, and its GUID.
pub fn model_description(node: &'static str, s: &ResolvedScenario) -> (String, String) {
    let vars = variables(node, s);
    let d = descriptions();
    let step = s.clock().dt_s() * unrep_msgs::flow::period_of(s, node) as f64;
    let mut units: Vec<&str> = vars.iter().filter_map(|v| unit_of(v.field)).collect();
    units.sort();
    units.dedup();
    let mut body = String::new();
    body += &format!(
        "  <CoSimulation modelIdentifier=\"{}\" canHandleVariableCommunicationStepSize=\"false\" canInterpolateInputs=\"false\" maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\"/>\n",
        model_identifier(node)
    );
    body += "  <UnitDefinitions>\n";
    for u in &units {
        body += &format!("    <Unit name=\"{}\"/>\n", xml_escape(u));
    }
    body += "  </UnitDefinitions>\n";
    body += &format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{step}\"/>\n",
        s.scenario.duration_s
    );
    body += "  <ModelVariables>\n";
    for (i, v) in vars.iter().enumerate() {
        let unit = unit_of(v.field)
            .map(|u| format!(" unit=\"{}\"", xml_escape(u)))
            .unwrap_or_default();
        let (causality, extra, real) = match v.causality {
            Causality::Output => (
                "output",
                " initial=\"calculated\"",
                format!("<Real{unit}/>"),
            ),
            Causality::Input => (
                "input",
                "",
                format!("<Real start=\"{:?}\"{unit}/>", v.start),
            ),
        };
        body += &format!(
            "    <ScalarVariable name=\"{}\" valueReference=\"{i}\" causality=\"{causality}\" variability=\"discrete\"{extra} description=\"{}\">{real}</ScalarVariable>\n",
            xml_escape(&v.name),
            xml_escape(&description(&d, v))
        );
    }
    body += "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
    let outputs: Vec<usize> = (0..vars.len())
        .filter(|&i| vars[i].causality == Causality::Output)
        .collect();
    for i in &outputs {
        body += &format!("      <Unknown index=\"{}\" dependencies=\"\"/>\n", i + 1);
    }
    body += "    </Outputs>\n    <InitialUnknowns>\n";
    for i in &outputs {
        body += &format!("      <Unknown index=\"{}\" dependencies=\"\"/>\n", i + 1);
    }
    body += "    </InitialUnknowns>\n  </ModelStructure>\n";
    let scenario = serde_json::to_string(s).expect("plain data");
    let digest = Sha256::digest(format!("{node}\n{body}\n{scenario}").as_bytes());
    let h: String = digest.iter().take(16).map(|b| format!("{b:02x}")).collect();
    let guid = format!(
        "{{{}-{}-{}-{}-{}}}",
        &h[0..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..32]
    );
    let xml = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"unrep {node}\" guid=\"{guid}\" description=\"{}\" author=\"unrep\" generationTool=\"unrep {}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n{body}</fmiModelDescription>\n",
        xml_escape(&format!(
            "The {node} node of unrep (scenario {}, profile {}, seed {}): the same library as `unrep run`",
            s.scenario.name,
            s.profile(),
            s.seed()
        )),
        env!("CARGO_PKG_VERSION")
    );
    (xml, guid)
}

/// Where the unrep-fmu library was built: beside this program, or in its
/// `deps/`; `UNREP_FMU_LIB` overrides.
pub fn library() -> anyhow::Result<PathBuf> {
    if let Ok(p) = std::env::var("UNREP_FMU_LIB") {
        return Ok(PathBuf::from(p));
    }
    let exe = std::env::current_exe()?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    // The newer of the two: a build of a dependent package refreshes
    // deps/ only, the one beside the binary is a `cargo build -p` of it.
    let newest = [
        dir.join("libunrep_fmu.so"),
        dir.join("deps/libunrep_fmu.so"),
    ]
    .into_iter()
    .filter_map(|c| Some((std::fs::metadata(&c).ok()?.modified().ok()?, c)))
    .max_by_key(|(m, _)| *m);
    if let Some((_, c)) = newest {
        return Ok(c);
    }
    anyhow::bail!(
        "the FMU library libunrep_fmu.so is not beside {} (build it with `cargo build --release -p unrep-fmu`, or set UNREP_FMU_LIB)",
        exe.display()
    )
}

/// Writes `node`'s FMU into `dir`; returns its path.
pub fn export(
    node: &'static str,
    s: &ResolvedScenario,
    lib: &Path,
    dir: &Path,
) -> anyhow::Result<PathBuf> {
    let (xml, guid) = model_description(node, s);
    let id = model_identifier(node);
    let path = dir.join(format!("{id}.fmu"));
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path)?);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    z.start_file("modelDescription.xml", opts)?;
    z.write_all(xml.as_bytes())?;
    z.start_file(
        format!("binaries/linux64/{id}.so"),
        opts.unix_permissions(0o755),
    )?;
    z.write_all(&std::fs::read(lib)?)?;
    z.start_file("resources/fmu.json", opts)?;
    let res = serde_json::json!({ "node": node, "guid": guid, "scenario": s });
    z.write_all(serde_json::to_string_pretty(&res)?.as_bytes())?;
    z.finish()?;
    Ok(path)
}

/// OspSystemStructure.xml: the FMUs of `nodes`, each output connected to
/// every input that reads it (the lockstep data flow).
pub fn osp_system_structure(s: &ResolvedScenario, nodes: &[&'static str]) -> String {
    let dt = s.clock().dt_s();
    let mut x = format!(
        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<OspSystemStructure xmlns=\"http://opensimulationplatform.com/MSMI/OSPSystemStructure\" version=\"0.1\">\n  <StartTime>0.0</StartTime>\n  <BaseStepSize>{dt}</BaseStepSize>\n  <Algorithm>fixedStep</Algorithm>\n  <Simulators>\n"
    );
    for n in nodes {
        let step = dt * unrep_msgs::flow::period_of(s, n) as f64;
        x += &format!(
            "    <Simulator name=\"{}\" source=\"{}.fmu\" stepSize=\"{step}\"/>\n",
            simulator(n),
            model_identifier(n)
        );
    }
    x += "  </Simulators>\n  <Connections>\n";
    for n in nodes {
        for v in variables(n, s) {
            if v.causality == Causality::Input && nodes.contains(&v.node) {
                x += &format!(
                    "    <VariableConnection>\n      <Variable simulator=\"{}\" name=\"{}\"/>\n      <Variable simulator=\"{}\" name=\"{}\"/>\n    </VariableConnection>\n",
                    simulator(v.node),
                    v.field,
                    simulator(n),
                    v.name
                );
            }
        }
    }
    x += "  </Connections>\n</OspSystemStructure>\n";
    x
}

/// The nodes `which` names: one (`plant`, `oiler.plant`), a ship's four
/// (`oiler`), or `all` (every ship's).
pub fn nodes(which: &str, s: &ResolvedScenario) -> Result<Vec<&'static str>, String> {
    let all = unrep_msgs::flow::node_names(s);
    if which == "all" {
        return Ok(all);
    }
    if let Some(n) = all.iter().find(|n| **n == which) {
        return Ok(vec![*n]);
    }
    if let Some(i) = s.ship_named(which).filter(|&i| s.ships[i].has_nodes()) {
        return Ok(unrep_msgs::flow::ship_nodes(s, i).to_vec());
    }
    let ships: Vec<&str> = s
        .ships
        .iter()
        .filter(|x| x.has_nodes())
        .map(|x| x.name())
        .collect();
    Err(format!(
        "`{which}`: a node of the run ({}), a ship with nodes ({}), or all",
        all.join(", "),
        ships.join(", ")
    ))
}
