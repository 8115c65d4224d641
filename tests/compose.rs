//! tests/containers.rs runs docker/ under podman; this quicker check keeps
//! it in step with the CLI: every service command in docker/compose.yaml must parse
//! with the current `unrep` (clap rejects unknown subcommands and flags
//! before it prints help), every config file it names must exist, and the
//! Dockerfile must copy what the commands read.

mod common;

/// The `command: [...]` arrays of compose.yaml (written as JSON flow sequences).
fn commands(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("command:"))
        .map(|a| serde_json::from_str(a.trim()).expect("command is a one-line JSON array"))
        .collect()
}

#[test]
fn every_compose_command_parses_and_names_existing_files() {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("docker/compose.yaml")).unwrap();
    let cmds = commands(&text);
    let services = [
        "router",
        "launcher",
        "plant",
        "disturbance",
        "sensor",
        "controller",
        "recorder",
    ];
    assert_eq!(cmds.len(), services.len(), "one command per service");
    for s in services {
        assert!(text.contains(&format!("\n  {s}:\n")), "service {s}");
    }
    for c in &cmds {
        let mut args: Vec<&str> = c.iter().map(String::as_str).collect();
        args.push("--help");
        let o = common::unrep(&args);
        assert!(o.status.success(), "{c:?}: {}", common::stderr(&o));
        for a in c.iter().filter(|a| a.starts_with("config/")) {
            assert!(
                root.join(a).is_file(),
                "{c:?} names {a}, which does not exist"
            );
        }
    }
    let docker = std::fs::read_to_string(root.join("docker/Dockerfile")).unwrap();
    assert!(docker.contains("COPY config /opt/unrep/config"));
    assert!(docker.contains("WORKDIR /opt/unrep"));
}
