//! `rig replay` of a run with touch sensors: the touch readings the network
//! was given are `ticks.csv` columns (docs/rig-protocol.md, "ticks.csv"),
//! optional so a log written before them still reads.

/// A trial of `variant` on the hardware scene changed by `set` (reset to
/// `seed`, as a rig experiment's trials are), in lockstep at time scale
/// 100, logged in `dir`.
fn logged_trial(
    variant: pnp::Variant,
    set: &[(&str, f64)],
    seed: u64,
    dir: &std::path::Path,
) -> rig::runner::TrialLog {
    use std::collections::BTreeMap;
    use std::sync::atomic::AtomicBool;
    let set: BTreeMap<String, f64> = set.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let mut rp = rig::VirtualParams::of_scene(rig::RigScene::Hardware, 173.4, 1, SCALE, true);
    rp.scene_params = rig::RigScene::Hardware.with_set(&set, 173.4).unwrap();
    let (link, handle) = rig::virtual_rig::spawn_in_memory(rp, None).unwrap();
    let mut trial = rig::RigTrial::new(variant, rig::RigScene::Hardware);
    trial.set_scene(set).unwrap();
    trial.seed = seed;
    trial.reset = true;
    trial.host.time_scale = SCALE;
    trial.host.lockstep = true;
    // As `rig experiment` runs them: the network at the physics' 1/240 s
    // per tick, the scene's pad pressure.
    trial.host.sns_dt_s = 1.0 / 240.0;
    trial.host.pad_psi = rig::RigScene::Hardware.pad_psi();
    trial.host.max_time_s = TOUCH_TRIAL_S;
    let mut s = rig::Session::open_clock(link, SCALE, trial.host.lockstep_tick_s()).unwrap();
    let log = rig::run_trial(&mut s, &trial, &AtomicBool::new(false)).unwrap();
    handle.stop().unwrap();
    rig::write_trial(dir, &trial, &log).unwrap();
    log
}

/// Rig time of the replay trials (s): a rig experiment's.
const TOUCH_TRIAL_S: f64 = 240.0;
/// Time scale of the replay trials.
const SCALE: f64 = 100.0;

/// `ticks.csv` of `dir` without its touch columns (as a log written before
/// they existed).
fn drop_touch_columns(dir: &std::path::Path) {
    let path = dir.join("ticks.csv");
    let mut rd = csv::Reader::from_path(&path).unwrap();
    let head = rd.headers().unwrap().clone();
    let keep: Vec<usize> = (0..head.len())
        .filter(|&i| !head[i].starts_with("touch_"))
        .collect();
    assert_eq!(keep.len(), head.len() - 6, "{head:?}");
    let mut wr = csv::Writer::from_writer(Vec::new());
    wr.write_record(keep.iter().map(|&i| &head[i])).unwrap();
    for r in rd.records() {
        let r = r.unwrap();
        wr.write_record(keep.iter().map(|&i| &r[i])).unwrap();
    }
    std::fs::write(&path, wr.into_inner().unwrap()).unwrap();
}

#[test]
fn a_touch_trial_replays_bit_for_bit_and_needs_its_touch_columns() {
    let dir = tempfile::tempdir().unwrap();
    let set = [
        ("touch_sensors", 1.0),
        ("grasper_z_yield_m", 0.04),
        ("muscle_vent_tau_s", 10.0),
    ];
    let log = logged_trial(pnp::Variant::Touch, &set, TOUCH_SEED, dir.path());
    // The network was given touch readings above its threshold.
    let touched = log
        .rows
        .iter()
        .filter(|r| {
            r.touch_top1_n + r.touch_top2_n + r.touch_top3_n > pnp::touch::TOUCH_THRESHOLD_N
        })
        .count();
    assert!(
        touched > 0,
        "no touch in {} ticks: {:?}",
        log.rows.len(),
        log.summary
    );
    assert!(rig::replay(dir.path()).unwrap().network_ticks > 100);
    // Without the touch columns the replay feeds 0 and differs.
    drop_touch_columns(dir.path());
    let e = rig::replay(dir.path()).unwrap_err().to_string();
    assert!(e.contains("replays as") && e.contains("ticks.csv"), "{e}");
}

/// A trial whose jaws come down on the box's top during a re-attempt.
/// Chosen by running the seeds 1000-1029 once a resting box is paused
/// while the jaws fly (docs/performance.md): 1003, 1007, 1010 and 1014
/// press on the top. Which seeds do shifts with any change of the physics:
/// 1006 (found in a `rig experiment --conditions k=29,touch` run's
/// ticks.csv) did before sleeping, 1004 and 1017 before flight beside the
/// awake box, 1005 before flight near it, 1000 before the pause.
const TOUCH_SEED: u64 = 1003;

#[test]
fn a_log_without_touch_columns_still_replays() {
    let dir = tempfile::tempdir().unwrap();
    logged_trial(pnp::Variant::Modulated, &[], 3, dir.path());
    drop_touch_columns(dir.path());
    assert!(rig::replay(dir.path()).unwrap().network_ticks > 100);
}
