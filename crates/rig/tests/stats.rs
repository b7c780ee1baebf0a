//! The experiment's statistics against values computed by hand (and by
//! scipy.stats.fisher_exact / statsmodels' Wilson interval), and its order.

use rig::experiment::{fisher_exact, parse_conditions, wilson, ExperimentSpec, RigTarget};
use rig::runner::{HostParams, Mapper};

#[test]
fn fisher_exact_matches_the_hypergeometric_sums() {
    // The paper's rows, 6/10 against 0/10: tables as or less likely than the
    // observed one are a = 6..10 and a = 0 (by symmetry); p = 0.010836.
    assert!((fisher_exact(6, 10, 0, 10) - 0.010_835_913_312_693_5).abs() < 1e-12);
    // Equal rows: p = 1.
    assert!((fisher_exact(10, 10, 10, 10) - 1.0).abs() < 1e-12);
    assert!((fisher_exact(3, 10, 3, 10) - 1.0).abs() < 1e-12);
    // 1/3 against 3/3: P(a=1) = C(3,1)C(3,3)/C(6,4) = 3/15 and P(a=3) = 1/15 are
    // the tables no more likely (P(a=2) = 9/15): p = 4/15 + ... = 0.4.
    assert!((fisher_exact(1, 3, 3, 3) - 0.4).abs() < 1e-12);
}

#[test]
fn wilson_interval_matches_the_closed_form() {
    let (lo, hi) = wilson(6, 10);
    // statsmodels proportion_confint(6, 10, method="wilson"): (0.31267, 0.83182).
    assert!(
        (lo - 0.312_673).abs() < 1e-5 && (hi - 0.831_821).abs() < 1e-5,
        "{lo} {hi}"
    );
    let (lo, hi) = wilson(0, 10);
    assert_eq!(lo, 0.0);
    assert!((hi - 0.277_533).abs() < 1e-5, "{hi}");
}

#[test]
fn eq_12_thresholds_and_scales_the_zeroed_pressures() {
    let m = Mapper::new(&HostParams::default(), [2.5, 2.4, 2.6], 0.028);
    // P_C = p - zero: 0.011, 0.019, 0.039 psi; minus P_th 0.010, 0.020, 0.029.
    let f = m.forces(&[3.0, 2.511, 2.419, 2.639]);
    assert!((f[0] - 1750.0 * 0.001).abs() < 1e-9, "{f:?}");
    assert_eq!(f[1], 0.0, "below threshold: no force");
    assert!((f[2] - 1750.0 * 0.010).abs() < 1e-9, "{f:?}");
}

#[test]
fn conditions_parse_strictly_and_the_order_is_blocked() {
    let c = parse_conditions("k=29,k=0").unwrap();
    assert_eq!((c[0].k, c[1].k), (29.0, 0.0));
    for bad in ["", "k=", "k=-1", "k=29,k=29", "tau=1", "k=nan", "29"] {
        assert!(parse_conditions(bad).is_err(), "{bad}");
    }
    let spec = ExperimentSpec {
        rig: RigTarget::Virtual,
        conditions: c,
        trials: 10,
        mass_g: 173.4,
        seed: 5,
        scene: rig::RigScene::Hardware,
        scene_set: Default::default(),
        host: HostParams::default(),
        params: rig::runner::hardware_controller_params(),
    };
    let order = spec.order();
    assert_eq!(order.len(), 20);
    for block in order.chunks(2) {
        let mut b = block.to_vec();
        b.sort_unstable();
        assert_eq!(b, vec![0, 1], "every block has each condition once");
    }
    assert_eq!(order, spec.order(), "the same seed, the same order");
    assert_ne!(
        order.chunks(2).filter(|b| b[0] == 0).count(),
        10,
        "shuffled"
    );
}

#[cfg(feature = "virtual")]
#[test]
fn virtual_names_the_in_process_virtual_rig() {
    assert_eq!(RigTarget::parse("virtual").unwrap(), RigTarget::Virtual);
}

/// A hardware-only build (`--no-default-features`) refuses a virtual rig
/// with an error naming the feature, before it writes anything.
#[cfg(not(feature = "virtual"))]
#[test]
fn without_the_virtual_feature_a_virtual_rig_is_refused_by_name() {
    struct Nobody;
    impl rig::experiment::Operator for Nobody {
        fn prepare(&mut self, _: usize, _: &str) -> Result<(), rig::RigError> {
            Ok(())
        }
        fn outcome(&mut self, _: usize, _: &str) -> Option<bool> {
            None
        }
    }
    let e = RigTarget::parse("virtual").unwrap_err();
    assert!(
        matches!(
            e,
            rig::RigError::Feature {
                feature: "virtual",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("cargo feature `virtual`"), "{e}");
    let spec = ExperimentSpec {
        rig: RigTarget::Virtual,
        conditions: parse_conditions("k=29").unwrap(),
        trials: 1,
        mass_g: 173.4,
        seed: 1,
        scene: rig::RigScene::Hardware,
        scene_set: Default::default(),
        host: HostParams::default(),
        params: rig::runner::hardware_controller_params(),
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exp");
    let stop = std::sync::atomic::AtomicBool::new(false);
    let e = rig::experiment::run(&spec, &out, &mut Nobody, &stop, &mut |_| {}).unwrap_err();
    assert!(matches!(e, rig::RigError::Feature { .. }), "{e:?}");
    assert!(!out.exists(), "nothing is written");
}
