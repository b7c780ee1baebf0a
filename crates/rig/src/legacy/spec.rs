//! `legacy:gantry=serial:PATH[@BAUD],grasper=serial:PATH[@BAUD][,NAME=VALUE]...`:
//! the two ports and the link's parameters (`docs/rig-protocol.md`).

use crate::error::RigError;
use crate::legacy::board::{ClosureFit, FIRMWARE_FULL_PSI};

/// A serial port and its speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Port {
    pub path: String,
    pub baud: u32,
}

/// The gantry's default speed (the authors' Marlin).
pub const GANTRY_BAUD: u32 = 115_200;
/// The grasper board's default speed (the authors' Teensy).
pub const GRASPER_BAUD: u32 = 460_800;

/// Machine coordinates (mm) of the controller frame's origin, `origin`:
/// in x and y the authors' start point (`initPos` 226/252 of their
/// `GantryController`, above their object). In z the controller's home
/// (z = 0) lies `-grasp_z_m` = 315 mm above its grasp height on both
/// scenes, and the authors grasped at machine z 16 mm (their start height
/// 200 mm less the 184 mm they descend to, `max_z_height` of their
/// `Hardware_SNS.py`), so z is 16 + 315 = 331 mm: the grasp height of the
/// controller frame is the authors'. The machine's z travel is 300 mm,
/// so the controller frame's top 31 mm are out of reach (clipped to the
/// top, where a trial starts); a trial lifts to about -45 mm.
pub const ORIGIN_MM: [f64; 3] = [226.0, 252.0, 331.0];
/// The authors' machine travel (mm, their `maxPos_mm`), `size`.
pub const SIZE_MM: [f64; 3] = [450.0, 480.0, 300.0];
/// The authors' steps per mm (their `M114` counts over 80, 80, 400), `steps`.
pub const STEPS_PER_MM: [f64; 3] = [80.0, 80.0, 400.0];

/// The legacy link: its two ports and parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LegacySpec {
    pub gantry: Port,
    pub grasper: Port,
    /// Closure (mm) -> closure-muscle pressure (psi): `fit=C3/C2/C1/C0`.
    pub fit: ClosureFit,
    /// Board polls averaged per tick (`polls`, the authors took 25).
    pub polls: u32,
    /// The tick the polls are spread over (s of rig time, `tick_s`).
    pub tick_s: f64,
    /// Set-point full scale (psi of byte 255, `full_psi`: the firmware's 12).
    pub full_psi: f64,
    /// Most motion queued in the gantry's planner (mm, `travel_mm`).
    pub travel_mm: f64,
    /// Machine coordinates of the controller frame's origin (mm, `origin=X/Y/Z`).
    pub origin_mm: [f64; 3],
    /// Machine travel (mm, `size=X/Y/Z`): moves are clipped to [0, size].
    pub size_mm: [f64; 3],
    /// Stepper steps per mm (`steps=X/Y/Z`), for `M114`'s counts.
    pub steps_per_mm: [f64; 3],
    /// Longest wait for a gantry line's `ok` (s of rig time, `gantry_timeout`).
    pub gantry_timeout_s: f64,
    /// Longest wait for the board's reply (s of rig time, `board_timeout`).
    pub board_timeout_s: f64,
    /// Home (`G28`) and go to the origin when the link opens (`home=1`).
    pub home: bool,
}

impl LegacySpec {
    fn new(gantry: Port, grasper: Port) -> LegacySpec {
        LegacySpec {
            gantry,
            grasper,
            fit: ClosureFit::default(),
            polls: 25,
            tick_s: 0.06,
            full_psi: FIRMWARE_FULL_PSI,
            travel_mm: 9.0,
            origin_mm: ORIGIN_MM,
            size_mm: SIZE_MM,
            steps_per_mm: STEPS_PER_MM,
            gantry_timeout_s: 0.25,
            board_timeout_s: 0.05,
            home: false,
        }
    }

    /// Parses the text after `legacy:`; `whole` is the address, for errors.
    pub fn parse(rest: &str, whole: &str) -> Result<LegacySpec, RigError> {
        let bad = |rule: String| RigError::Address {
            value: whole.to_string(),
            rule,
        };
        let (mut gantry, mut grasper) = (None, None);
        let mut sets = Vec::new();
        for part in rest.split(',').filter(|p| !p.is_empty()) {
            let (k, v) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("{part:?} is not NAME=VALUE")))?;
            match k {
                "gantry" => {
                    gantry = Some(port(v, GANTRY_BAUD).map_err(|r| bad(format!("gantry: {r}")))?)
                }
                "grasper" => {
                    grasper = Some(port(v, GRASPER_BAUD).map_err(|r| bad(format!("grasper: {r}")))?)
                }
                _ => sets.push((k, v)),
            }
        }
        let usage = "expected legacy:gantry=serial:PATH[@BAUD],grasper=serial:PATH[@BAUD]";
        let gantry = gantry.ok_or_else(|| bad(format!("the gantry= part is missing ({usage})")))?;
        let grasper =
            grasper.ok_or_else(|| bad(format!("the grasper= part is missing ({usage})")))?;
        let mut spec = LegacySpec::new(gantry, grasper);
        for (k, v) in sets {
            spec.set(k, v)?;
        }
        Ok(spec)
    }

    fn set(&mut self, k: &str, v: &str) -> Result<(), RigError> {
        let name = format!("legacy {k}");
        let num = |rule: &str| -> Result<f64, RigError> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| RigError::param(&name, v, rule))
        };
        let positive = |x: f64, rule: &str| {
            if x > 0.0 {
                Ok(x)
            } else {
                Err(RigError::param(&name, v, rule))
            }
        };
        match k {
            "fit" => {
                let c = triple_or_more::<4>(v).ok_or_else(|| {
                    RigError::param(&name, v, "expected four numbers C3/C2/C1/C0")
                })?;
                let fit = ClosureFit {
                    coeffs: c,
                    ..self.fit
                };
                fit.validate().map_err(|r| RigError::param(&name, v, &r))?;
                self.fit = fit;
            }
            "polls" => {
                let x = num("an integer in [1, 100]")?;
                if x.fract() != 0.0 || !(1.0..=100.0).contains(&x) {
                    return Err(RigError::param(&name, v, "an integer in [1, 100]"));
                }
                self.polls = x as u32;
            }
            "closure_full_mm" => {
                let fit = ClosureFit {
                    full_mm: positive(num("> 0 mm")?, "> 0 mm")?,
                    ..self.fit
                };
                fit.validate().map_err(|r| RigError::param(&name, v, &r))?;
                self.fit = fit;
            }
            "tick_s" => self.tick_s = positive(num("> 0 s")?, "> 0 s")?,
            "full_psi" => self.full_psi = positive(num("> 0 psi")?, "> 0 psi")?,
            "travel_mm" => self.travel_mm = positive(num("> 0 mm")?, "> 0 mm")?,
            "gantry_timeout" => self.gantry_timeout_s = positive(num("> 0 s")?, "> 0 s")?,
            "board_timeout" => self.board_timeout_s = positive(num("> 0 s")?, "> 0 s")?,
            "home" => {
                self.home = match v {
                    "1" | "yes" | "true" => true,
                    "0" | "no" | "false" => false,
                    _ => return Err(RigError::param(&name, v, "1 or 0")),
                }
            }
            "origin" | "size" | "steps" => {
                let t = triple_or_more::<3>(v)
                    .ok_or_else(|| RigError::param(&name, v, "expected X/Y/Z"))?;
                match k {
                    "origin" => self.origin_mm = t,
                    "size" => self.size_mm = t,
                    _ if t.iter().all(|&s| s > 0.0) => self.steps_per_mm = t,
                    _ => return Err(RigError::param(&name, v, "every axis > 0 steps/mm")),
                }
            }
            _ => {
                return Err(RigError::param(
                    "legacy",
                    k,
                    "unknown part (gantry, grasper, fit, closure_full_mm, polls, tick_s, full_psi, travel_mm, \
                     origin, size, steps, gantry_timeout, board_timeout, home)",
                ))
            }
        }
        Ok(())
    }

    /// Controller frame (mm) -> machine coordinates (mm), not clipped.
    pub fn to_machine(&self, p: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| p[i] + self.origin_mm[i])
    }

    /// Machine coordinates (mm) -> controller frame (mm).
    pub fn from_machine(&self, m: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| m[i] - self.origin_mm[i])
    }

    /// Within the machine's travel.
    pub fn clip_machine(&self, m: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| m[i].clamp(0.0, self.size_mm[i]))
    }
}

/// `serial:PATH[@BAUD]`.
fn port(v: &str, default_baud: u32) -> Result<Port, String> {
    let rest = v
        .strip_prefix("serial:")
        .ok_or_else(|| format!("{v:?}: expected serial:PATH[@BAUD]"))?;
    let (path, baud) = match rest.rsplit_once('@') {
        Some((p, b)) => (
            p,
            b.parse::<u32>().ok().filter(|&b| b > 0).ok_or_else(|| {
                format!("{v:?}: the baud rate after @ must be a positive integer")
            })?,
        ),
        None => (rest, default_baud),
    };
    if path.is_empty() {
        return Err(format!("{v:?}: the path is empty"));
    }
    Ok(Port {
        path: path.to_string(),
        baud,
    })
}

/// `N` numbers separated by `/`.
fn triple_or_more<const N: usize>(v: &str) -> Option<[f64; N]> {
    let xs: Vec<f64> = v
        .split('/')
        .map(|s| s.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()?;
    xs.try_into().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_ports_defaults_and_parameters() {
        let s = LegacySpec::parse(
            "gantry=serial:/dev/ttyUSB0,grasper=serial:/dev/ttyACM0@921600,polls=5,travel_mm=6",
            "legacy:...",
        )
        .unwrap();
        assert_eq!(s.gantry.baud, GANTRY_BAUD);
        assert_eq!(s.grasper.baud, 921_600);
        assert_eq!((s.polls, s.travel_mm), (5, 6.0));
        let miss = LegacySpec::parse("grasper=serial:/dev/x", "legacy:grasper=serial:/dev/x")
            .unwrap_err()
            .to_string();
        assert!(miss.contains("gantry= part is missing"), "{miss}");
        let miss = LegacySpec::parse("gantry=serial:/dev/x", "w")
            .unwrap_err()
            .to_string();
        assert!(miss.contains("grasper= part is missing"), "{miss}");
        let bad = LegacySpec::parse("gantry=serial:/a,grasper=serial:/b,fit=1/2", "w")
            .unwrap_err()
            .to_string();
        assert!(bad.contains("legacy fit = 1/2"), "{bad}");
    }
}
