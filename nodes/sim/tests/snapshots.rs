//! Issue 12: every node model's snapshot is complete. For each node, in
//! each shipped scenario and both profiles (and both controllers), a node
//! driven with the inputs of an uninterrupted run is saved after 20 steps
//! chosen at random; each snapshot goes through JSON text (as it would go
//! into a log) into a freshly built node, which then runs to the end of the
//! scenario: every output is bit-identical to the uninterrupted run's.
#![allow(clippy::too_many_lines)]

use rand::{Rng, SeedableRng};
use unrep_msgs::{initial_messages, Fields, Node, ResolvedScenario, Snapshot, StepOutputs};

fn scenario(name: &str, profile: unrep_msgs::Profile, controller: &str) -> ResolvedScenario {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../config/scenarios/{name}.toml"));
    // The supply ship on its track: the two-ship node models read the
    // receiving ship's own plant alone.
    let mut s = unrep_sim::load_scenario(&path, Some(profile), None).unwrap();
    s.scenario.supply.kinematic = Some(true);
    s.remade().unwrap().with_controller(controller)
}

/// The bit patterns of an output's fields (and its step).
fn bits(o: &dyn Fields) -> Vec<u64> {
    let mut v = vec![o.time().step];
    o.for_each_f64(&mut |_, x| v.push(x.to_bits()));
    v
}

/// Drives node `N` through the run `outs` (outputs of every step), saving
/// after the steps `at`; restores each snapshot into a fresh node and
/// checks its outputs from the next step to the end.
fn check<N: Node + Snapshot>(
    s: &ResolvedScenario,
    outs: &[StepOutputs],
    at: &[u64],
    build: impl Fn() -> N,
    input: impl Fn(&StepOutputs) -> N::Input,
    output: impl Fn(&StepOutputs) -> &N::Output,
) -> usize {
    let period = unrep_msgs::flow::period_of(s, N::NAME);
    let clock = s.clock();
    let init = initial_messages(s);
    let prev = |k: u64| if k == 0 { &init } else { &outs[k as usize - 1] };
    let run_from = |node: &mut N, from: u64| {
        let mut n = 0;
        for k in from..outs.len() as u64 {
            if !k.is_multiple_of(period) {
                continue;
            }
            let got = node.step(clock.at(k), &input(prev(k))).unwrap();
            assert_eq!(
                bits(&got),
                bits(output(&outs[k as usize])),
                "{} restored ({}, {}): output differs at step {k}",
                N::NAME,
                s.scenario.name,
                s.profile()
            );
            n += 1;
        }
        n
    };
    // The uninterrupted node, saved after each chosen step.
    let mut a = build();
    let mut snaps = vec![];
    for k in 0..outs.len() as u64 {
        if k.is_multiple_of(period) {
            let got = a.step(clock.at(k), &input(prev(k))).unwrap();
            assert_eq!(
                bits(&got),
                bits(output(&outs[k as usize])),
                "{} drive",
                N::NAME
            );
        }
        if at.contains(&k) {
            snaps.push((k, serde_json::to_string(&a.save()).unwrap()));
        }
    }
    let mut checked = 0;
    for (k, text) in snaps {
        let mut b = build();
        b.restore(&serde_json::from_str(&text).unwrap()).unwrap();
        checked += run_from(&mut b, k + 1);
    }
    checked
}

#[test]
fn every_node_restored_from_a_snapshot_continues_bit_identically() {
    use unrep_msgs::Profile::{Corrected, Thesis1996};
    let cases = [
        ("unrep-calm", Thesis1996, "conning-officer"),
        ("unrep-noise", Thesis1996, "conning-officer"),
        ("unrep-full", Thesis1996, "conning-officer"),
        ("unrep-full", Thesis1996, "station-keeper"),
        ("unrep-calm", Corrected, "conning-officer"),
        ("unrep-noise", Corrected, "station-keeper"),
        ("unrep-full", Corrected, "conning-officer"),
        ("unrep-full", Corrected, "station-keeper"),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    for (name, profile, controller) in cases {
        let s = scenario(name, profile, controller);
        let mut r = unrep_sim::InProcess::new(&s).unwrap();
        // The receiving ship's outputs (the supply ship is on its track).
        let outs: Vec<StepOutputs> = (0..=s.steps()).map(|_| r.step().unwrap()[1]).collect();
        let last = s.steps();
        let at: Vec<u64> = (0..20).map(|_| rng.gen_range(0..last)).collect();
        let n = [
            check(
                &s,
                &outs,
                &at,
                || unrep_plant::Plant::new(&s),
                |o| unrep_plant::PlantInput {
                    command: o.controller,
                    disturbance: o.disturbance,
                },
                |o| &o.plant,
            ),
            check(
                &s,
                &outs,
                &at,
                || unrep_disturbance::DisturbanceNode::new(&s),
                |o| o.plant,
                |o| &o.disturbance,
            ),
            check(
                &s,
                &outs,
                &at,
                || unrep_sensor::Sensor::new(&s),
                |o| o.plant,
                |o| &o.sensor,
            ),
            check(
                &s,
                &outs,
                &at,
                || unrep_controller::Controller::new(&s).unwrap(),
                |o| o.sensor,
                |o| &o.controller,
            ),
        ];
        assert!(n.iter().all(|&c| c > 20), "{name}: outputs checked {n:?}");
    }
}

#[test]
fn a_snapshot_of_another_node_or_controller_is_refused_with_its_name() {
    let s = scenario(
        "unrep-full",
        unrep_msgs::Profile::Corrected,
        "conning-officer",
    );
    let mut plant = unrep_plant::Plant::new(&s);
    let sensor = unrep_sensor::Sensor::new(&s);
    let e = plant.restore(&sensor.save()).unwrap_err();
    assert_eq!(e.node, "plant");
    let sk = scenario(
        "unrep-full",
        unrep_msgs::Profile::Corrected,
        "station-keeper",
    );
    let mut co = unrep_controller::Controller::new(&s).unwrap();
    let other = unrep_controller::Controller::new(&sk).unwrap();
    let e = co.restore(&other.save()).unwrap_err();
    assert!(e.to_string().contains("controller"), "{e}");
}
