//! The messages of `SceneParams::validate` and the order of its checks.
//!
//! Each scene below breaks many parameters at once; validating it, repairing
//! the parameter the error names and validating again walks every check that
//! scene fails, in order. The expected lists are the exact messages.

use scene::{GrasperError, SceneParams};

/// Puts the parameter `name` (as an error names it) back to its default.
fn repair(p: &mut SceneParams, name: &str) {
    let d = SceneParams::default();
    let index = |s: &str| s[s.len() - 2..s.len() - 1].parse::<usize>().unwrap();
    match name {
        "dt_s" => p.dt_s = d.dt_s,
        "gravity_m_s2" => p.gravity_m_s2 = d.gravity_m_s2,
        "pressure_psi" => p.pressure_psi = d.pressure_psi,
        "jaw_friction" => p.jaw_friction = d.jaw_friction,
        "object_friction" => p.object_friction = d.object_friction,
        "floor_friction" => p.floor_friction = d.floor_friction,
        "object_size_m" => p.object_size_m = d.object_size_m,
        n if n.starts_with("object_size_m[") => {
            p.object_size_m[index(n)] = d.object_size_m[index(n)]
        }
        "object_mass_kg" => p.object_mass_kg = d.object_mass_kg,
        n if n.starts_with("object_start_m[") => {
            p.object_start_m[index(n)] = d.object_start_m[index(n)]
        }
        n if n.starts_with("target_m[") => p.target_m[index(n)] = d.target_m[index(n)],
        "grasp_z_m" => p.grasp_z_m = d.grasp_z_m,
        "gantry_max_speed_m_s" => p.gantry_max_speed_m_s = d.gantry_max_speed_m_s,
        "gantry_z_max_force_n" => p.gantry_z_max_force_n = d.gantry_z_max_force_n,
        "travel_x_m" => p.travel_x_m = d.travel_x_m,
        "travel_y_m" => p.travel_y_m = d.travel_y_m,
        "travel_z_m" => p.travel_z_m = d.travel_z_m,
        "jaw_travel_m" => p.jaw_travel_m = d.jaw_travel_m,
        "jaw_max_force_n" => p.jaw_max_force_n = d.jaw_max_force_n,
        "jaw_max_speed_m_s" => p.jaw_max_speed_m_s = d.jaw_max_speed_m_s,
        "jaw_open_radius_m" => p.jaw_open_radius_m = d.jaw_open_radius_m,
        n if n.starts_with("pad_size_m[") => p.pad_size_m[index(n)] = d.pad_size_m[index(n)],
        "jaw_mass_kg" => p.jaw_mass_kg = d.jaw_mass_kg,
        "jaw_damping_ratio" => p.jaw_damping_ratio = d.jaw_damping_ratio,
        "solver_iterations" => p.solver_iterations = d.solver_iterations,
        "contact_frequency_hz" => p.contact_frequency_hz = d.contact_frequency_hz,
        "contact_damping_ratio" => p.contact_damping_ratio = d.contact_damping_ratio,
        "gripper_noise_m" => p.gripper_noise_m = d.gripper_noise_m,
        "gantry_accel_m_s2" => p.gantry_accel_m_s2 = d.gantry_accel_m_s2,
        "muscle_tau_s" => p.muscle_tau_s = d.muscle_tau_s,
        "muscle_full_psi" => p.muscle_full_psi = d.muscle_full_psi,
        "pad_psi_per_n" => p.pad_psi_per_n = d.pad_psi_per_n,
        "pad_offset_psi" => p.pad_offset_psi = d.pad_offset_psi,
        "pad_noise_psi" => p.pad_noise_psi = d.pad_noise_psi,
        "psi_quantum" => p.psi_quantum = d.psi_quantum,
        "pad_tau_s" => p.pad_tau_s = d.pad_tau_s,
        "pad_psi_max" => p.pad_psi_max = d.pad_psi_max,
        "muscle_vent_tau_s" => p.muscle_vent_tau_s = d.muscle_vent_tau_s,
        "grasper_z_yield_m" => p.grasper_z_yield_m = d.grasper_z_yield_m,
        "touch_sensors" => p.touch_sensors = d.touch_sensors,
        "touch_noise_n" => p.touch_noise_n = d.touch_noise_n,
        other => panic!("an error named an unknown parameter {other:?}"),
    }
}

/// Every message `validate` gives on the way from `p` to a valid scene.
fn walk(mut p: SceneParams) -> Vec<String> {
    let mut messages = Vec::new();
    while let Err(e) = p.validate() {
        assert!(
            messages.len() < 100,
            "repairs do not converge: {messages:?}"
        );
        messages.push(e.to_string());
        let name = match e {
            GrasperError::InvalidParameter { name, .. }
            | GrasperError::InvalidCount { name, .. } => name,
            _ => unreachable!("validate names fields: {e}"),
        };
        repair(&mut p, name);
    }
    messages
}

#[test]
fn non_finite_values_are_refused_in_order() {
    let n = f64::NAN;
    let p = SceneParams {
        dt_s: n,
        gravity_m_s2: n,
        pressure_psi: n,
        jaw_friction: n,
        object_friction: n,
        floor_friction: n,
        object_size_m: [n; 3],
        object_mass_kg: n,
        object_start_m: [n; 2],
        target_m: [n; 2],
        grasp_z_m: n,
        gantry_max_speed_m_s: n,
        gantry_z_max_force_n: n,
        travel_x_m: [n; 2],
        travel_y_m: [n; 2],
        travel_z_m: [n; 2],
        jaw_travel_m: n,
        jaw_max_force_n: n,
        jaw_max_speed_m_s: n,
        jaw_open_radius_m: n,
        pad_size_m: [n; 3],
        jaw_mass_kg: n,
        jaw_damping_ratio: n,
        solver_iterations: 0,
        contact_frequency_hz: n,
        contact_damping_ratio: n,
        gripper_noise_m: n,
        gantry_accel_m_s2: n,
        muscle_tau_s: n,
        muscle_full_psi: n,
        pad_psi_per_n: n,
        pad_offset_psi: n,
        pad_noise_psi: n,
        psi_quantum: n,
        pad_tau_s: n,
        pad_psi_max: n,
        muscle_vent_tau_s: n,
        grasper_z_yield_m: n,
        touch_sensors: n,
        touch_noise_n: n,
    };
    let got = walk(p);
    let expected: &[&str] = &[
        "invalid dt_s = NaN: must be in (0, 0.1] s",
        "invalid gravity_m_s2 = NaN: must be >= 0",
        "invalid pressure_psi = NaN: must be in (0, 10] psi",
        "invalid jaw_friction = NaN: must be >= 0",
        "invalid object_friction = NaN: must be >= 0",
        "invalid floor_friction = NaN: must be >= 0",
        "invalid object_size_m[0] = NaN: must be > 0 m",
        "invalid object_size_m[1] = NaN: must be > 0 m",
        "invalid object_size_m[2] = NaN: must be > 0 m",
        "invalid object_mass_kg = NaN: must be > 0 kg",
        "invalid object_start_m[0] = NaN: must be finite",
        "invalid object_start_m[1] = NaN: must be finite",
        "invalid target_m[0] = NaN: must be finite",
        "invalid target_m[1] = NaN: must be finite",
        "invalid grasp_z_m = NaN: must be finite",
        "invalid gantry_max_speed_m_s = NaN: must be > 0 m/s",
        "invalid gantry_z_max_force_n = NaN: must be > 0 N",
        "invalid travel_x_m = NaN: minimum must be <= 0 (home is 0)",
        "invalid travel_y_m = NaN: minimum must be <= 0 (home is 0)",
        "invalid travel_z_m = NaN: minimum must be <= 0 (home is 0)",
        "invalid jaw_travel_m = NaN: must be > 0 m",
        "invalid jaw_max_force_n = NaN: must be > 0 N",
        "invalid jaw_max_speed_m_s = NaN: must be > 0 m/s",
        "invalid jaw_open_radius_m = NaN: must be > 0 m",
        "invalid pad_size_m[0] = NaN: must be > 0 m",
        "invalid pad_size_m[1] = NaN: must be > 0 m",
        "invalid pad_size_m[2] = NaN: must be > 0 m",
        "invalid jaw_mass_kg = NaN: must be > 0 kg",
        "invalid jaw_damping_ratio = NaN: must be >= 0",
        "invalid solver_iterations = 0: must be in 1..=64",
        "invalid contact_frequency_hz = NaN: must be > 0 Hz",
        "invalid contact_damping_ratio = NaN: must be > 0",
        "invalid gripper_noise_m = NaN: must be >= 0 m",
        "invalid gantry_accel_m_s2 = NaN: must be in [0, 100] m/s² (0 = no limit)",
        "invalid muscle_tau_s = NaN: must be in [0, 10] s (0 = no lag)",
        "invalid muscle_full_psi = NaN: must be in (0, 30] psi",
        "invalid pad_psi_per_n = NaN: must be in (0, 1] psi/N",
        "invalid pad_offset_psi = NaN: must be in [0, 1] psi",
        "invalid pad_noise_psi = NaN: must be in [0, 1] psi",
        "invalid psi_quantum = NaN: must be in (0, 0.1] psi",
        "invalid pad_tau_s = NaN: must be in [0, 10] s (0 = no lag)",
        "invalid pad_psi_max = NaN: must be in [1, 10] psi, where the soft-jaw law is valid",
        "invalid muscle_vent_tau_s = NaN: must be in [0, 60] s (0 = muscle_tau_s)",
        "invalid grasper_z_yield_m = NaN: must be in [0, 0.1] m",
        "invalid touch_sensors = NaN: must be 0 (none) or 1 (fitted)",
        "invalid touch_noise_n = NaN: must be in [0, 10] N",
    ];
    assert_eq!(got, expected);
}

#[test]
fn out_of_range_values_are_refused_in_order() {
    let p = SceneParams {
        dt_s: 0.2,
        gravity_m_s2: -1.0,
        pressure_psi: 10.5,
        jaw_friction: -0.1,
        object_friction: -0.1,
        floor_friction: -0.1,
        object_size_m: [0.0, -0.01, 0.0],
        object_mass_kg: 0.0,
        grasp_z_m: 0.0,
        gantry_max_speed_m_s: 0.0,
        gantry_z_max_force_n: -1.0,
        travel_x_m: [0.1, 0.2],
        travel_y_m: [-0.3, -0.1],
        travel_z_m: [0.1, -0.1],
        jaw_travel_m: 0.0,
        jaw_max_force_n: 0.0,
        jaw_max_speed_m_s: 0.0,
        jaw_open_radius_m: 0.0,
        pad_size_m: [0.0, 0.0, -1.0],
        jaw_mass_kg: 0.0,
        jaw_damping_ratio: -1.0,
        solver_iterations: 65,
        contact_frequency_hz: 0.0,
        contact_damping_ratio: 0.0,
        gripper_noise_m: -0.001,
        gantry_accel_m_s2: 101.0,
        muscle_tau_s: -0.1,
        muscle_full_psi: 31.0,
        pad_psi_per_n: 0.0,
        pad_offset_psi: 1.5,
        pad_noise_psi: -0.002,
        psi_quantum: 0.0,
        pad_tau_s: 11.0,
        pad_psi_max: 0.5,
        muscle_vent_tau_s: -1.0,
        grasper_z_yield_m: 0.2,
        touch_sensors: 2.0,
        touch_noise_n: -0.1,
        ..SceneParams::default()
    };
    let got = walk(p);
    let expected: &[&str] = &[
        "invalid dt_s = 0.2: must be in (0, 0.1] s",
        "invalid gravity_m_s2 = -1: must be >= 0",
        "invalid pressure_psi = 10.5: must be in (0, 10] psi",
        "invalid jaw_friction = -0.1: must be >= 0",
        "invalid object_friction = -0.1: must be >= 0",
        "invalid floor_friction = -0.1: must be >= 0",
        "invalid object_size_m[0] = 0: must be > 0 m",
        "invalid object_size_m[1] = -0.01: must be > 0 m",
        "invalid object_size_m[2] = 0: must be > 0 m",
        "invalid object_mass_kg = 0: must be > 0 kg",
        "invalid gantry_max_speed_m_s = 0: must be > 0 m/s",
        "invalid gantry_z_max_force_n = -1: must be > 0 N",
        "invalid travel_x_m = 0.1: minimum must be <= 0 (home is 0)",
        "invalid travel_y_m = -0.1: maximum must be >= 0 (home is 0)",
        "invalid travel_z_m = 0.1: minimum must be <= 0 (home is 0)",
        "invalid grasp_z_m = 0: must be < 0 m (below home)",
        "invalid jaw_travel_m = 0: must be > 0 m",
        "invalid jaw_max_force_n = 0: must be > 0 N",
        "invalid jaw_max_speed_m_s = 0: must be > 0 m/s",
        "invalid jaw_open_radius_m = 0: must be > 0 m",
        "invalid pad_size_m[0] = 0: must be > 0 m",
        "invalid pad_size_m[1] = 0: must be > 0 m",
        "invalid pad_size_m[2] = -1: must be > 0 m",
        "invalid jaw_mass_kg = 0: must be > 0 kg",
        "invalid jaw_damping_ratio = -1: must be >= 0",
        "invalid solver_iterations = 65: must be in 1..=64",
        "invalid contact_frequency_hz = 0: must be > 0 Hz",
        "invalid contact_damping_ratio = 0: must be > 0",
        "invalid gripper_noise_m = -0.001: must be >= 0 m",
        "invalid gantry_accel_m_s2 = 101: must be in [0, 100] m/s² (0 = no limit)",
        "invalid muscle_tau_s = -0.1: must be in [0, 10] s (0 = no lag)",
        "invalid muscle_full_psi = 31: must be in (0, 30] psi",
        "invalid pad_psi_per_n = 0: must be in (0, 1] psi/N",
        "invalid pad_offset_psi = 1.5: must be in [0, 1] psi",
        "invalid pad_noise_psi = -0.002: must be in [0, 1] psi",
        "invalid psi_quantum = 0: must be in (0, 0.1] psi",
        "invalid pad_tau_s = 11: must be in [0, 10] s (0 = no lag)",
        "invalid pad_psi_max = 0.5: must be in [1, 10] psi, where the soft-jaw law is valid",
        "invalid muscle_vent_tau_s = -1: must be in [0, 60] s (0 = muscle_tau_s)",
        "invalid grasper_z_yield_m = 0.2: must be in [0, 0.1] m",
        "invalid touch_sensors = 2: must be 0 (none) or 1 (fitted)",
        "invalid touch_noise_n = -0.1: must be in [0, 10] N",
    ];
    assert_eq!(got, expected);
}

#[test]
fn rules_between_parameters_are_refused_in_order() {
    // Travel maxima below home, jaw travel beyond the open radius, and a box
    // too wide for the open jaws.
    let p = SceneParams {
        travel_x_m: [-0.2, -0.1],
        travel_z_m: [-0.5, -0.1],
        jaw_travel_m: 0.05,
        object_size_m: [0.2, 0.039, 0.0345],
        ..SceneParams::default()
    };
    let got = walk(p);
    let expected: &[&str] = &[
        "invalid travel_x_m = -0.1: maximum must be >= 0 (home is 0)",
        "invalid travel_z_m = -0.1: maximum must be >= 0 (home is 0)",
        "invalid jaw_travel_m = 0.05: must be < jaw_open_radius_m",
        "invalid object_size_m = 0.1: the box must fit between the open jaws (its extent along a jaw < jaw_open_radius_m)",
    ];
    assert_eq!(got, expected);
}
