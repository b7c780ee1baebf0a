//! The rules of the network format's numbers, each written once:
//! [`NetworkSpec::validate`](crate::NetworkSpec::validate) applies them to a
//! description, [`Network::refresh`](crate::Network::refresh) to a compiled
//! network's parameters, so both refuse the same values with the same words.
//!
//! A value that is not finite breaks every rule; the message then says
//! "must be finite" whatever the rule.

use crate::error::{ItemRef, SpecError};

/// The rule of one numeric field: its name, the test a finite value must
/// pass and the words of a violation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rule {
    pub(crate) field: &'static str,
    ok: fn(f64) -> bool,
    text: &'static str,
}

impl Rule {
    /// A rule of `field`: finite values passing `ok`, else `text`.
    pub(crate) const fn new(field: &'static str, ok: fn(f64) -> bool, text: &'static str) -> Rule {
        Rule { field, ok, text }
    }

    /// The words of a violation by a finite value.
    pub(crate) fn text(self) -> &'static str {
        self.text
    }

    /// True when `value` is finite and passes the test.
    #[inline]
    pub(crate) fn holds(self, value: f64) -> bool {
        value.is_finite() && (self.ok)(value)
    }

    /// The error for `value` of `item` (call it when the rule does not hold).
    pub(crate) fn error(self, item: ItemRef, value: f64) -> SpecError {
        SpecError::InvalidValue {
            item,
            field: self.field,
            value,
            rule: if value.is_finite() {
                self.text
            } else {
                "must be finite"
            },
        }
    }

    /// `Ok` when the rule holds for `value`, else the error naming `item()`
    /// (built only then).
    #[inline]
    pub(crate) fn check(self, value: f64, item: impl FnOnce() -> ItemRef) -> Result<(), SpecError> {
        if self.holds(value) {
            Ok(())
        } else {
            Err(self.error(item(), value))
        }
    }
}

/// A field that only has to be finite.
const fn finite(field: &'static str) -> Rule {
    Rule {
        field,
        ok: |_| true,
        text: "must be finite",
    }
}

/// A neuron's membrane time constant: 0 follows `h_hat` within the step.
pub(crate) const TAU: Rule = Rule {
    field: "tau",
    ok: |v| v >= 0.0,
    text: "must be >= 0 s",
};
pub(crate) const BIAS: Rule = finite("bias");
pub(crate) const INIT: Rule = finite("init");
/// Modulation strength: 0 leaves the output unmodulated.
pub(crate) const K: Rule = Rule {
    field: "k",
    ok: |v| v >= 0.0,
    text: "must be >= 0",
};
/// Modulation time constant: the update divides by `tau_m + dt c`, and
/// with beta = 0 and u = 0 also `c` is 0.
pub(crate) const TAU_M: Rule = Rule {
    field: "tau_m",
    ok: |v| v > 0.0,
    text: "must be > 0 s",
};
pub(crate) const DELAY: Rule = Rule {
    field: "delay",
    ok: |v| v >= 0.0,
    text: "must be >= 0 s",
};
pub(crate) const BETA: Rule = Rule {
    field: "beta",
    ok: |v| (0.0..=1.0).contains(&v),
    text: "must be in [0, 1]",
};
/// A synapse's `W` (any sign).
pub(crate) const W: Rule = finite("w");
/// A synapse's conductance `V`: `g = 1 + V y` stays >= 1.
pub(crate) const V: Rule = Rule {
    field: "v",
    ok: |v| v >= 0.0,
    text: "must be >= 0",
};
/// The `v` of an input's entry of a compiled row.
pub(crate) const INPUT_V: Rule = Rule {
    field: "v",
    ok: |v| v == 0.0,
    text: "must be 0 (an input has no conductance)",
};
/// An input's gain (any sign).
pub(crate) const GAIN: Rule = finite("gain");
/// A modulatory link's mask weight.
pub(crate) const WEIGHT: Rule = Rule {
    field: "weight",
    ok: |v| v >= 0.0,
    text: "must be >= 0",
};

/// The modulation exponent: +1 amplifies, -1 divides the output.
pub(crate) fn alpha(alpha: i64, item: impl FnOnce() -> ItemRef) -> Result<(), SpecError> {
    if alpha == 1 || alpha == -1 {
        Ok(())
    } else {
        Err(SpecError::InvalidValue {
            item: item(),
            field: "alpha",
            value: alpha as f64,
            rule: "must be +1 or -1",
        })
    }
}

/// A time step: finite and > 0.
pub(crate) fn dt(dt: f64) -> Result<(), SpecError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(SpecError::BadDt(dt))
    }
}
