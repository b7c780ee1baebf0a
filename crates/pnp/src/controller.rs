//! The closed loop's glue: observation -> named network inputs, one network
//! step, motor neurons -> gantry set-points and closure. No decision is
//! made here; every phase change comes from the network's dynamics.

use scene::{Command, Observation};
use sns::{compile, Network, NetworkSpec, State};

use crate::error::PnpError;
use crate::network::{build, FORCE_NEURONS, INPUTS, JAW_SCALE_M, MOTORS, PHASES};
use crate::params::{ControllerParams, Variant};
use crate::stiffness::{PAD_MOTOR, PAD_SCALE_PSI};
use crate::touch::TOUCH_INPUTS;

/// Nominal positions the network is given (m, gantry frame): the object is
/// not tracked, as in the authors' controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Task {
    /// Gantry point at which the jaws meet the object.
    pub object_m: [f64; 3],
    /// Gantry point at which the object is released.
    pub target_m: [f64; 3],
}

impl Task {
    /// The task of a scene: its grasp and release points.
    pub fn of_scene(p: &scene::SceneParams) -> Task {
        Task {
            object_m: p.object_grasp_point(),
            target_m: p.target_release_point(),
        }
    }
}

/// The network inputs (in [`INPUTS`] order) for one observation.
pub fn inputs(obs: &Observation, task: &Task) -> [f64; INPUTS.len()] {
    // The sensors, never the physics truth.
    sensed_inputs(obs.sensed_gantry_m, obs.sensed_jaw_forces_n, task)
}

/// The network inputs (in [`INPUTS`] order) from sensor values alone: the
/// sensed gantry position (m, gantry frame) and the per-jaw contact forces
/// (N, or the hardware's Eq 12 force units). [`inputs`] is this on an
/// [`Observation`]; a hardware rig calls it with its own readings.
pub fn sensed_inputs(gantry_m: [f64; 3], forces_n: [f64; 3], task: &Task) -> [f64; INPUTS.len()] {
    let (g, o, t, f) = (gantry_m, task.object_m, task.target_m, forces_n);
    [
        g[0], g[1], g[2], o[0], o[1], o[2], t[0], t[1], t[2], f[0], f[1], f[2],
    ]
}

/// A neuron of the compiled controller network (its index in the state).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NeuronId(usize);

/// An input of the compiled controller network (its index in the input vector).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputId(usize);

/// A compiled controller and its state.
#[derive(Debug, Clone)]
pub struct Controller {
    variant: Variant,
    spec: NetworkSpec,
    net: Network,
    state: State,
    task: Task,
    phases: [NeuronId; PHASES.len()],
    motors: [NeuronId; MOTORS.len()],
    forces: [NeuronId; FORCE_NEURONS.len()],
    /// The pad pressure motor neuron, in a network that has one.
    pad: Option<NeuronId>,
    /// Where each [`INPUTS`] entry goes in the network's input vector.
    input_slots: [InputId; INPUTS.len()],
    /// The sensor values of the last step, in [`INPUTS`] order.
    last_inputs: [f64; INPUTS.len()],
    /// The network's input vector, as long as the network has inputs.
    net_inputs: Vec<f64>,
    /// Where each [`TOUCH_INPUTS`] entry goes, in a network that has it.
    touch_slots: [Option<InputId>; TOUCH_INPUTS.len()],
    /// The touch readings the next step feeds (N; 0 where none is given).
    touch_n: [f64; TOUCH_INPUTS.len()],
}

/// Refuses a network that lacks an input or neuron the controller reads or
/// drives ([`INPUTS`], [`PHASES`], [`MOTORS`], [`FORCE_NEURONS`]), naming
/// every one that is missing, or that has inputs the controller does not
/// drive (they would stay at 0 unseen), naming them.
pub fn check_network(spec: &NetworkSpec) -> Result<(), PnpError> {
    let inputs = spec.input_names();
    let neurons = spec.neuron_names();
    let mut missing: Vec<String> = INPUTS
        .iter()
        .filter(|n| !inputs.contains(n))
        .map(|n| format!("input {n}"))
        .collect();
    missing.extend(
        PHASES
            .iter()
            .chain(&MOTORS)
            .chain(&FORCE_NEURONS)
            .filter(|n| !neurons.contains(n))
            .map(|n| format!("neuron {n}")),
    );
    if !missing.is_empty() {
        return Err(PnpError::MissingNames(missing.join(", ")));
    }
    let mut extra: Vec<&str> = Vec::new();
    for n in inputs {
        if !INPUTS.contains(&n) && !TOUCH_INPUTS.contains(&n) && !extra.contains(&n) {
            extra.push(n);
        }
    }
    if extra.is_empty() {
        Ok(())
    } else {
        Err(PnpError::UnknownInputs(extra.join(", ")))
    }
}

/// The neurons named `names` (the builder creates them all).
fn neurons<const N: usize>(net: &Network, names: [&str; N]) -> Result<[NeuronId; N], PnpError> {
    let mut out = [NeuronId(0); N];
    for (o, n) in out.iter_mut().zip(names) {
        *o = NeuronId(
            net.index_of(n)
                .ok_or_else(|| PnpError::MissingNeuron(n.to_string()))?,
        );
    }
    Ok(out)
}

impl Controller {
    /// Builds and compiles the controller for time step `dt` (s).
    pub fn new(
        variant: Variant,
        params: &ControllerParams,
        task: Task,
        dt: f64,
    ) -> Result<Controller, PnpError> {
        params.validate()?;
        Controller::from_spec(variant, build(variant, params), task, dt)
    }

    /// A controller running `spec` (e.g. a trained network file) in place
    /// of the built network of `variant`. The file must have every input of
    /// [`INPUTS`] and every neuron of [`PHASES`], [`MOTORS`] and
    /// [`FORCE_NEURONS`]; otherwise the error names all that are missing.
    /// Its inputs are put in [`INPUTS`] order (see [`crate::network::order_inputs`]).
    pub fn from_spec(
        variant: Variant,
        mut spec: NetworkSpec,
        task: Task,
        dt: f64,
    ) -> Result<Controller, PnpError> {
        check_network(&spec)?;
        crate::network::order_inputs(&mut spec);
        spec.dt = Some(dt);
        let net = compile(&spec, dt)?;
        let mut input_slots = [InputId(0); INPUTS.len()];
        for (slot, name) in input_slots.iter_mut().zip(INPUTS) {
            *slot = InputId(
                net.input_index(name)
                    .ok_or_else(|| PnpError::MissingNeuron(format!("input {name}")))?,
            );
        }
        Ok(Controller {
            input_slots,
            net_inputs: vec![0.0; net.input_names().len()],
            variant,
            phases: neurons(&net, PHASES)?,
            motors: neurons(&net, MOTORS)?,
            forces: neurons(&net, FORCE_NEURONS)?,
            pad: net.index_of(PAD_MOTOR).map(NeuronId),
            touch_slots: TOUCH_INPUTS.map(|n| net.input_index(n).map(InputId)),
            touch_n: [0.0; TOUCH_INPUTS.len()],
            state: net.state(),
            spec,
            net,
            task,
            last_inputs: [0.0; INPUTS.len()],
        })
    }

    /// The variant.
    pub fn variant(&self) -> Variant {
        self.variant
    }
    /// The network description (what `export-network` writes).
    pub fn spec(&self) -> &NetworkSpec {
        &self.spec
    }
    /// The compiled network.
    pub fn network(&self) -> &Network {
        &self.net
    }
    /// The network state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// The inputs of the last step, in [`INPUTS`] order.
    pub fn last_inputs(&self) -> &[f64; INPUTS.len()] {
        &self.last_inputs
    }

    /// One control step: observation in, command out.
    pub fn step(&mut self, obs: &Observation) -> Command {
        self.set_touch_n(obs.sensed_touch_n);
        self.step_sensed(obs.sensed_gantry_m, obs.sensed_jaw_forces_n)
    }

    /// The touch readings (N, in [`TOUCH_INPUTS`] order) the next
    /// [`Controller::step_sensed`] feeds to a network that has the touch
    /// inputs (the touch controller); others ignore them. A rig without
    /// touch sensors leaves them at 0.
    pub fn set_touch_n(&mut self, touch_n: [f64; TOUCH_INPUTS.len()]) {
        self.touch_n = touch_n;
    }

    /// One control step from sensor values alone (see [`sensed_inputs`]):
    /// what [`Controller::step`] does, for a caller without an [`Observation`].
    pub fn step_sensed(&mut self, gantry_m: [f64; 3], forces_n: [f64; 3]) -> Command {
        self.last_inputs = sensed_inputs(gantry_m, forces_n, &self.task);
        for (&InputId(slot), &x) in self.input_slots.iter().zip(&self.last_inputs) {
            self.net_inputs[slot] = x;
        }
        for (slot, &x) in self.touch_slots.iter().zip(&self.touch_n) {
            if let Some(InputId(slot)) = *slot {
                self.net_inputs[slot] = x;
            }
        }
        self.net.step(&mut self.state, &self.net_inputs);
        self.command()
    }

    /// The command encoded by the motor neurons now.
    pub fn command(&self) -> Command {
        let y = self.state.y();
        let [mx, my, mz, mj] = self.motors.map(|NeuronId(i)| y[i]);
        Command {
            gantry_m: [0.4 * mx - 0.2, 0.4 * my - 0.2, -mz],
            closure_m: JAW_SCALE_M * mj,
        }
    }

    /// The pads' cavity pressure the network commands now (psi,
    /// [`PAD_SCALE_PSI`] times the output of `motor_pad`), `None` for a
    /// network without that neuron (the pads keep the scene's pressure).
    pub fn pad_pressure_psi(&self) -> Option<f64> {
        self.pad
            .map(|NeuronId(i)| PAD_SCALE_PSI * self.state.y()[i])
    }

    /// The most active command neuron (0..8): the current phase.
    pub fn phase(&self) -> usize {
        let y = self.state.y();
        let mut best = 0;
        for (k, &NeuronId(i)) in self.phases.iter().enumerate() {
            if y[i] > y[self.phases[best].0] {
                best = k;
            }
        }
        best
    }

    /// Output of command neuron `k` (0..8).
    pub fn phase_activity(&self, k: usize) -> f64 {
        self.state.y()[self.phases[k].0]
    }

    /// Modulation activity `a` of the three force neurons.
    pub fn modulation(&self) -> [f64; 3] {
        self.forces.map(|NeuronId(i)| self.state.a()[i])
    }
}
