//! The touch sensors on the rig path: the `STATE` frame's optional touch
//! fields (all six or none, docs/rig-protocol.md) and the rig experiment's
//! touch conditions.

use rig::experiment::parse_conditions;
use rig::frame::{decode, encode, Body, Frame, Status};

fn state(touch_n: Option<[f64; 6]>) -> Frame {
    Frame {
        seq: 7,
        body: Body::State {
            ack: 6,
            rig_time_s: 1.5,
            gantry_mm: [1.0, -2.0, -300.5],
            pressure_psi: [12.0, 1.51, 1.52, 1.53],
            samples: 14,
            status: Status::Armed,
            object_mm: Some([0.0, 0.0, 17.25]),
            touch_n,
        },
    }
}

#[test]
fn a_state_carries_the_touch_readings_or_none_and_nothing_in_between() {
    for t in [None, Some([0.0, 2.5, 0.125, 0.0, 0.0, 1e-3])] {
        let f = state(t);
        assert_eq!(decode(&encode(&f)).unwrap(), f);
    }
    let line = String::from_utf8(encode(&state(None))).unwrap();
    assert!(line.starts_with("$STATE,7,6,1.5,1,-2,-300.5,12,1.51,1.52,1.53,14,ARMED,0,0,17.25*"));
    // Three of the six touch fields: refused.
    let body = "STATE,7,6,1.5,1,-2,-300.5,12,1.51,1.52,1.53,14,ARMED,0,0,17.25,1,2,3";
    let crc = rig::frame::crc32(body.as_bytes());
    let partial = format!("${body}*{crc:08X}\n");
    assert!(decode(partial.as_bytes()).is_err());
}

#[test]
fn touch_conditions_parse_and_bad_ones_are_refused_naming_them() {
    let c = parse_conditions("k=29,touch,touch:k=0").unwrap();
    assert_eq!(c.len(), 3);
    assert_eq!(c[1].variant, pnp::Variant::Touch);
    assert_eq!((c[1].k, c[2].k), (29.0, 0.0));
    assert_eq!(c[0].variant, pnp::Variant::Modulated);
    for bad in ["touchy", "touch:k=-1", "touch,touch:k=29", "grip:k=1"] {
        let e = parse_conditions(bad).unwrap_err().to_string();
        assert!(e.contains("--conditions"), "{bad}: {e}");
    }
}
