//! Shared by the integration tests: a small deterministic generator, the
//! data sets drawn from it, and the finite-difference derivative the
//! gradient checks compare with.

use sns::NetworkSpec;
use train::engine::Engine;
use train::grad::{accumulate_with, Gradient, Kernel, Need};
use train::params::{get, project, set, ParamId, ParamKind};
use train::{Dataset, Model, Sequence};

/// A small deterministic generator (SplitMix64) for test networks and data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    #[allow(dead_code)]
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// The derivative at `p0` of parameter `id`'s loss `at(d)` (the loss at
/// `p0 + d`), Richardson-extrapolated from step sizes e and e/2 (e = 1e-5
/// of the value, of 0.01 s for a tau: the loss varies with tau on the
/// scale of dt); None when the two differ (a clip pattern or a rectified
/// synapse switching within the step; 1e-10 absolute is the rounding of
/// the loss over e). At a range boundary (tau = 0, v = 0, g = 0) the
/// one-sided derivative, from the quadratic through p0 + e, p0 + 2e,
/// p0 + 3e (not p0 itself: at v = 0 the engine takes its exact g = 1
/// path, whose rounding differs); elsewhere the central difference. Both
/// err as e^2.
pub fn finite_difference(id: ParamId, p0: f64, at: impl Fn(f64) -> f64) -> Option<f64> {
    let on_edge = project(id.kind, p0 - 1e-3) != p0 - 1e-3;
    let fd = |e: f64| {
        if on_edge {
            (-2.5 * at(e) + 4.0 * at(2.0 * e) - 1.5 * at(3.0 * e)) / e
        } else {
            (at(e) - at(-e)) / (2.0 * e)
        }
    };
    let floor = if id.kind == ParamKind::Tau { 0.01 } else { 1.0 };
    let e = 1e-5 * p0.abs().max(floor);
    let (f1, f2) = (fd(e), fd(e / 2.0));
    let scale = f1.abs().max(f2.abs()).max(1e-8);
    if (f1 - f2).abs() > 1e-7 * scale + 1e-10 {
        return None;
    }
    Some((4.0 * f2 - f1) / 3.0)
}

/// A network's targets for inputs `x` over `steps` steps (row-major).
pub type Truth<'a> = &'a dyn Fn(&[f64], usize) -> Vec<f64>;

/// Piecewise-constant data: `nin` inputs redrawn as `amplitude x U(0, 1)`
/// every `hold` steps, one sequence per entry of `lens`. The targets on
/// `targets` are `truth(x, steps)` (row-major, `steps x targets.len()`), or
/// with no truth random in (0, 1) with every 5th cell unscored (NaN, an
/// empty cell in a file).
#[allow(dead_code)]
pub fn piecewise_data(
    seed: u64,
    nin: usize,
    targets: &[usize],
    lens: &[usize],
    (hold, amplitude): (usize, f64),
    truth: Option<Truth>,
) -> Dataset {
    let mut r = Rng(seed);
    let sequences = lens
        .iter()
        .enumerate()
        .map(|(s, &steps)| {
            let (mut x, mut cur) = (Vec::new(), vec![0.0; nin]);
            for t in 0..steps {
                if t % hold == 0 {
                    cur.iter_mut().for_each(|c| *c = amplitude * r.next());
                }
                x.extend_from_slice(&cur);
            }
            let y = match truth {
                Some(truth) => truth(&x, steps),
                None => (0..steps * targets.len())
                    .map(|c| if c % 5 == 3 { f64::NAN } else { r.next() })
                    .collect(),
            };
            Sequence {
                label: format!("s{s}"),
                steps,
                x,
                y,
            }
        })
        .collect();
    Dataset {
        targets: targets.to_vec(),
        target_names: targets.iter().map(|&i| format!("n{i}")).collect(),
        sequences,
    }
}

/// Checks every parameter of `params` (with its analytic derivative in
/// `grad`) against [`finite_difference`] of `loss` (the loss of the
/// network with that one value moved): each must agree to 1e-6 relative
/// (1e-10 absolute). Returns the names checked and how many were skipped
/// (disagreeing differences: a clip or a rectified synapse switching
/// within the step). `context` prefixes a failure's message.
#[allow(dead_code)]
pub fn compare_with_finite_differences(
    model: &Model,
    spec: &NetworkSpec,
    params: &[(ParamId, String)],
    grad: &[f64],
    loss: impl Fn(&NetworkSpec) -> f64,
    context: &str,
) -> (Vec<String>, usize) {
    let (mut checked, mut skipped) = (Vec::new(), 0);
    for ((id, name), &g) in params.iter().zip(grad) {
        let p0 = get(model, *id);
        let at = |e: f64| {
            let (mut m, mut s) = (model.clone(), spec.clone());
            set(&mut m, &mut s, *id, p0 + e);
            loss(&s)
        };
        let Some(fdv) = finite_difference(*id, p0, at) else {
            skipped += 1;
            eprintln!("{context}skipped {name}");
            continue;
        };
        let err = (g - fdv).abs();
        assert!(
            err <= 1e-6 * g.abs().max(fdv.abs()) + 1e-10,
            "{context}{name}: analytic {g:e}, finite differences {fdv:e}"
        );
        checked.push(name.clone());
    }
    (checked, skipped)
}

/// The gradient of every sequence of `data` from the portable kernel with a
/// whole tape, after asserting that every kernel this machine supports
/// gives the same bits, with checkpoints (tape 0) and without. Returns it
/// and how many kernel and tape combinations ran.
#[allow(dead_code)]
pub fn same_bits_from_every_kernel(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
) -> (Gradient, usize) {
    let seqs: Vec<usize> = (0..data.sequences.len()).collect();
    let need = Some(Need::ALL);
    let mut whole = Gradient::zeros(model);
    accumulate_with(
        Kernel::Portable,
        engine,
        model,
        data,
        &seqs,
        &mut whole,
        need,
        usize::MAX,
    );
    let mut ran = 0;
    for k in [Kernel::Portable, Kernel::Avx512] {
        if !k.is_supported() {
            continue;
        }
        for tape in [0, usize::MAX] {
            let mut g = Gradient::zeros(model);
            accumulate_with(k, engine, model, data, &seqs, &mut g, need, tape);
            assert_eq!(g, whole, "{k:?}, tape {tape}");
            ran += 1;
        }
    }
    (whole, ran)
}
