//! Scene snapshots like the paper's Fig. 4C: a 3D view of the gantry, the
//! three jaws, the box and the target at each phase transition of a trial,
//! drawn by the project itself. Every body is a box; its faces are
//! projected orthographically (azimuth -60°, elevation 25°), culled when
//! they face away, sorted back to front (painter's algorithm), shaded by a
//! fixed light and drawn as polygons of a [`Panel`]. No GPU, no system
//! packages.

use std::path::Path;

use grasper::SceneParams;
use pnp::PHASES;
use report::plot::RGBColor;
use serde::Serialize;

use pnp::score::SUCCESS_RADIUS_M;
use report::files::write_csv_atomic;
use report::plot::{Figure, Panel, Polygon};

use super::figures::phase_runs;
use super::record::{Pose, Recording};
use super::spec::TrialSpec;
use crate::LabError;

/// Most snapshots in a strip (the first ones and the last are kept).
pub const MAX_SNAPSHOTS: usize = 12;

type V3 = [f64; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// An orthographic camera: screen right, screen up, and toward the viewer.
struct Camera {
    right: V3,
    up: V3,
    toward: V3,
}

impl Camera {
    fn new(azimuth_deg: f64, elevation_deg: f64) -> Camera {
        let (p, t) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
        Camera {
            right: [-p.sin(), p.cos(), 0.0],
            up: [-t.sin() * p.cos(), -t.sin() * p.sin(), t.cos()],
            toward: [t.cos() * p.cos(), t.cos() * p.sin(), t.sin()],
        }
    }
    fn project(&self, p: V3) -> (f64, f64) {
        (dot(p, self.right), dot(p, self.up))
    }
}

/// A solid box: centre, three half-axis vectors, colour.
struct Cuboid {
    centre: V3,
    axes: [V3; 3],
    color: RGBColor,
}

/// Rotates `v` by the unit quaternion (x, y, z, w).
fn rotate(q: [f64; 4], v: V3) -> V3 {
    let u = [q[0], q[1], q[2]];
    let w = q[3];
    let t = cross(u, v).map(|c| 2.0 * c);
    let c = cross(u, t);
    [
        v[0] + w * t[0] + c[0],
        v[1] + w * t[1] + c[1],
        v[2] + w * t[2] + c[2],
    ]
}

/// Scales a colour by a light factor in [0, 1].
fn shade(c: RGBColor, f: f64) -> RGBColor {
    let s = |v: u8| (f64::from(v) * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(s(c.0), s(c.1), s(c.2))
}

/// The visible faces of `cuboids` as shaded polygons, back to front.
fn faces(cam: &Camera, cuboids: &[Cuboid]) -> Vec<Polygon> {
    let light = {
        let l: V3 = [0.3, -0.5, 0.8];
        let n = dot(l, l).sqrt();
        l.map(|v| v / n)
    };
    let mut out: Vec<(f64, Polygon)> = Vec::new();
    for b in cuboids {
        for axis in 0..3 {
            for sign in [-1.0, 1.0] {
                let n = b.axes[axis].map(|v| v * sign);
                let len = dot(n, n).sqrt();
                if len == 0.0 {
                    continue;
                }
                let normal = n.map(|v| v / len);
                if dot(normal, cam.toward) <= 0.0 {
                    continue;
                }
                let centre = [0, 1, 2].map(|k| b.centre[k] + n[k]);
                let (u, v) = (b.axes[(axis + 1) % 3], b.axes[(axis + 2) % 3]);
                let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                    .map(|(a, c)| [0, 1, 2].map(|k| centre[k] + a * u[k] + c * v[k]));
                let lit = 0.55 + 0.45 * dot(normal, light).max(0.0);
                out.push((
                    dot(centre, cam.toward),
                    Polygon {
                        points: corners.iter().map(|&p| cam.project(p)).collect(),
                        fill: shade(b.color, lit),
                        stroke: Some(shade(b.color, 0.45)),
                    },
                ));
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.into_iter().map(|(_, p)| p).collect()
}

const BOX: RGBColor = RGBColor(0xE6, 0x9F, 0x00);
const PAD: RGBColor = RGBColor(0x00, 0x72, 0xB2);
const GANTRY: RGBColor = RGBColor(0x9A, 0x9A, 0x9A);
const FLOOR: RGBColor = RGBColor(0xF2, 0xF2, 0xEE);
const TARGET: RGBColor = RGBColor(0xD5, 0x5E, 0x00);

/// The bodies of the scene at `pose`: box, three pads, carriage plate, arms, rod.
fn bodies(scene: &SceneParams, pose: &Pose) -> Vec<Cuboid> {
    let home = 0.5 * scene.object_size_m[2] - scene.grasp_z_m;
    let g = pose.gantry_m;
    let pad_z = home + g[2];
    let [w, h, t] = scene.pad_size_m;
    let q = pose.object_rotation;
    let half = scene.object_size_m.map(|v| 0.5 * v);
    let mut out = vec![Cuboid {
        centre: pose.object_m,
        axes: [
            rotate(q, [half[0], 0.0, 0.0]),
            rotate(q, [0.0, half[1], 0.0]),
            rotate(q, [0.0, 0.0, half[2]]),
        ],
        color: BOX,
    }];
    let top = pad_z + 0.5 * h + 0.012;
    let reach = scene.jaw_open_radius_m + t;
    for (i, &a) in [0.0f64, 120.0, 240.0].iter().enumerate() {
        let (c, s) = (a.to_radians().cos(), a.to_radians().sin());
        let r = scene.jaw_open_radius_m + 0.5 * t - pose.jaw_travel_m[i];
        out.push(Cuboid {
            centre: [g[0] + r * c, g[1] + r * s, pad_z],
            axes: [
                [0.5 * t * c, 0.5 * t * s, 0.0],
                [-0.5 * w * s, 0.5 * w * c, 0.0],
                [0.0, 0.0, 0.5 * h],
            ],
            color: PAD,
        });
        // The jaw's arm: from the carriage down to the pad's back.
        let rb = r + 0.5 * t + 0.004;
        out.push(Cuboid {
            centre: [g[0] + rb * c, g[1] + rb * s, 0.5 * (pad_z + top)],
            axes: [
                [0.004 * c, 0.004 * s, 0.0],
                [-0.006 * s, 0.006 * c, 0.0],
                [0.0, 0.0, 0.5 * (top - pad_z)],
            ],
            color: GANTRY,
        });
    }
    out.push(Cuboid {
        centre: [g[0], g[1], top + 0.006],
        axes: [[reach, 0.0, 0.0], [0.0, reach, 0.0], [0.0, 0.0, 0.006]],
        color: GANTRY,
    });
    out.push(Cuboid {
        centre: [g[0], g[1], 0.5 * (top + 0.012 + 0.48)],
        axes: [
            [0.008, 0.0, 0.0],
            [0.0, 0.008, 0.0],
            [0.0, 0.0, 0.5 * (0.48 - top - 0.012)],
        ],
        color: GANTRY,
    });
    out
}

/// The floor patch and the target ring, drawn under everything.
fn ground(cam: &Camera, scene: &SceneParams) -> Vec<Polygon> {
    let (lo, hi) = (-0.09, 0.24);
    let floor = Polygon {
        points: [(lo, lo), (hi, lo), (hi, hi), (lo, hi)]
            .iter()
            .map(|&(x, y)| cam.project([x, y, 0.0]))
            .collect(),
        fill: FLOOR,
        stroke: Some(RGBColor(0xC8, 0xC8, 0xC0)),
    };
    let ring = |r: f64| -> Vec<(f64, f64)> {
        (0..48)
            .map(|i| {
                let a = std::f64::consts::TAU * f64::from(i) / 48.0;
                cam.project([
                    scene.target_m[0] + r * a.cos(),
                    scene.target_m[1] + r * a.sin(),
                    0.0,
                ])
            })
            .collect()
    };
    vec![
        floor,
        Polygon {
            points: ring(SUCCESS_RADIUS_M),
            fill: RGBColor(0xF6, 0xD8, 0xC4),
            stroke: Some(TARGET),
        },
    ]
}

/// The steps to snapshot: the first step of each phase run (flicker removed)
/// and the last step, at most [`MAX_SNAPSHOTS`].
pub fn transitions(rec: &Recording) -> Vec<usize> {
    let mut steps: Vec<usize> = phase_runs(&rec.trace).iter().map(|r| r.0).collect();
    if let Some(last) = rec.trace.len().checked_sub(1) {
        if steps.last() != Some(&last) {
            steps.push(last);
        }
    }
    if steps.len() > MAX_SNAPSHOTS {
        let last = steps[steps.len() - 1];
        steps.truncate(MAX_SNAPSHOTS - 1);
        steps.push(last);
    }
    steps
}

/// One row of `snapshots.csv`: when each snapshot was taken and what it shows.
#[derive(Debug, Clone, Serialize)]
pub struct SnapshotRow {
    /// One-based snapshot number (panel order).
    pub snapshot: usize,
    pub time_s: f64,
    pub phase_name: &'static str,
    pub gantry_true_x_m: f64,
    pub gantry_true_y_m: f64,
    pub gantry_true_z_m: f64,
    pub object_x_m: f64,
    pub object_y_m: f64,
    pub object_z_m: f64,
}

/// The snapshot strip of `steps` as a figure (4 columns).
pub fn snapshot_figure(spec: &TrialSpec, rec: &Recording, steps: &[usize]) -> Figure {
    let scene = spec.scene();
    let cam = Camera::new(-60.0, 25.0);
    // A fixed view box holding the whole workspace, same in every panel.
    let corners: Vec<(f64, f64)> = [
        [-0.09, -0.09, 0.0],
        [0.24, 0.24, 0.0],
        [0.24, -0.09, 0.0],
        [-0.09, 0.24, 0.0],
        [0.0, 0.0, 0.5],
        [0.15, 0.15, 0.5],
    ]
    .iter()
    .map(|&p| cam.project(p))
    .collect();
    let fold = |f: fn(&(f64, f64)) -> f64| {
        corners
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            })
    };
    let (xr, yr) = (fold(|p| p.0), fold(|p| p.1));
    let panels = steps
        .iter()
        .enumerate()
        .filter_map(|(k, &i)| {
            let (row, pose) = (rec.trace.get(i)?, rec.poses.get(i)?);
            let mut p = Panel::new(
                format!("{}: t = {:.2} s, {}", k + 1, row.time_s, PHASES[row.phase]),
                "",
                "",
            );
            p.hide_axes = true;
            p.x_range = Some(xr);
            p.y_range = Some(yr);
            p.polygons = ground(&cam, &scene);
            p.polygons.extend(faces(&cam, &bodies(&scene, pose)));
            Some(p)
        })
        .collect();
    Figure {
        title: Some(format!("Snapshots at each phase change: {}", spec.title())),
        panels,
        cols: 4,
        panel_size: (380, 400),
        legend: Vec::new(),
    }
}

/// Writes `<stem>.png`, `<stem>.svg` and `<stem>.csv` for `steps`.
pub fn write_snapshots(
    spec: &TrialSpec,
    rec: &Recording,
    steps: &[usize],
    stem: &Path,
) -> Result<(), LabError> {
    let rows: Vec<SnapshotRow> = steps
        .iter()
        .enumerate()
        .filter_map(|(k, &i)| {
            let r = rec.trace.get(i)?;
            Some(SnapshotRow {
                snapshot: k + 1,
                time_s: r.time_s,
                phase_name: r.phase_name,
                gantry_true_x_m: r.gantry_true_x_m,
                gantry_true_y_m: r.gantry_true_y_m,
                gantry_true_z_m: r.gantry_true_z_m,
                object_x_m: r.object_x_m,
                object_y_m: r.object_y_m,
                object_z_m: r.object_z_m,
            })
        })
        .collect();
    let mut csv = stem.as_os_str().to_owned();
    csv.push(".csv");
    write_csv_atomic(Path::new(&csv), &rows)?;
    Ok(snapshot_figure(spec, rec, steps).render(stem)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_axes_are_orthonormal_and_faces_are_culled() {
        let c = Camera::new(-60.0, 25.0);
        for (a, b) in [(c.right, c.up), (c.up, c.toward), (c.right, c.toward)] {
            assert!(dot(a, b).abs() < 1e-12);
        }
        assert!((dot(c.up, c.up) - 1.0).abs() < 1e-12);
        // A cube shows exactly three faces to a camera off every axis.
        let cube = Cuboid {
            centre: [0.0; 3],
            axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            color: BOX,
        };
        assert_eq!(faces(&c, &[cube]).len(), 3);
        // The identity quaternion leaves vectors alone; a half turn about z flips x.
        assert_eq!(
            rotate([0.0, 0.0, 0.0, 1.0], [1.0, 2.0, 3.0]),
            [1.0, 2.0, 3.0]
        );
        let r = rotate([0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
        assert!((r[0] + 1.0).abs() < 1e-12 && r[1].abs() < 1e-12);
    }
}
