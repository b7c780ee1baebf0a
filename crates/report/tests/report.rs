//! Integration tests for `report::plot` and `report::files`: figures render to real
//! PNG/SVG files with visible text, and result files are written atomically.

use std::fs;
use std::path::Path;

use report::files::{write_atomic, write_csv_atomic, write_json_atomic};
use report::plot::{Band, Figure, Panel, Series, SeriesStyle, PALETTE, TITLE_HEIGHT};
use report::ReportError;

/// Two panels side by side: two series each (one with SEM whiskers), three
/// phase bands of which two share the label "hold".
fn two_panel_figure() -> Figure {
    let t: Vec<f64> = (0..=40).map(|i| f64::from(i) * 0.1).collect();
    let sns: Vec<(f64, f64)> = t.iter().map(|&x| (x, 10.0 * (1.0 - (-x).exp()))).collect();
    let base: Vec<(f64, f64)> = t.iter().map(|&x| (x, 8.0 * x / 4.0)).collect();
    let bands = vec![
        Band {
            x0: 0.0,
            x1: 1.0,
            label: "approach".into(),
            color: 0,
        },
        Band {
            x0: 1.0,
            x1: 2.5,
            label: "hold".into(),
            color: 1,
        },
        Band {
            x0: 3.0,
            x1: 3.5,
            label: "hold".into(),
            color: 1,
        },
    ];
    let mut pressure = Panel::new("Grasp pressure", "time (s)", "pressure (psi)");
    pressure.series = vec![
        Series::new("SNS", sns, SeriesStyle::Line),
        Series::new("baseline", base, SeriesStyle::LineMarkers).with_y_err(vec![0.4; t.len()]),
    ];
    pressure.bands = bands;

    let mut success = Panel::new("Success rate", "object mass (kg)", "success (%)");
    success.series = vec![
        Series::new(
            "SNS",
            vec![(0.1, 95.0), (0.2, 90.0), (0.3, 70.0)],
            SeriesStyle::Markers,
        )
        .with_y_err(vec![2.0, 3.0, 5.0]),
        Series::new(
            "open loop",
            vec![(0.1, 80.0), (0.2, f64::NAN), (0.3, 40.0)],
            SeriesStyle::LineMarkers,
        ),
    ];
    success.y_range = Some((0.0, 100.0));

    Figure {
        title: Some("Figure 5: grasping".into()),
        panels: vec![pressure, success],
        cols: 2,
        panel_size: (640, 420),
        legend: Vec::new(),
    }
}

fn be_u32(b: &[u8]) -> u32 {
    u32::from_be_bytes([b[0], b[1], b[2], b[3]])
}

fn is_dark(p: &image::Rgb<u8>) -> bool {
    p.0.iter().all(|&c| c < 90)
}

#[test]
fn two_panel_figure_renders_png_with_visible_text_and_marks() {
    let dir = tempfile::tempdir().unwrap();
    let fig = two_panel_figure();
    fig.render(&dir.path().join("fig5")).unwrap();

    let png = fs::read(dir.path().join("fig5.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    // 2 columns x 640 px; 1 row x 420 px plus the title strip.
    assert_eq!(be_u32(&png[16..20]), 2 * 640);
    assert_eq!(be_u32(&png[20..24]), 420 + TITLE_HEIGHT);

    let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    assert_eq!(img.dimensions(), (1280, 420 + TITLE_HEIGHT));
    let dark = img.pixels().filter(|p| is_dark(p)).count();
    assert!(
        dark > 2_000,
        "only {dark} dark pixels: axes and text missing?"
    );
    // Only the title's glyphs are drawn in the title strip, so dark pixels
    // there mean the bundled font really rasterised.
    let title_ink = (0..TITLE_HEIGHT)
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| is_dark(img.get_pixel(x, y)))
        .count();
    assert!(title_ink > 100, "title strip has {title_ink} dark pixels");
    // The first series is drawn in the first palette colour.
    let c = PALETTE[0];
    let first = img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count();
    assert!(
        first > 200,
        "only {first} pixels of the first series colour"
    );
}

#[test]
fn svg_keeps_axis_series_and_band_labels_as_text() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fig5.svg");
    two_panel_figure().render_svg(&path).unwrap();
    let svg = fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg"));
    for text in [
        "time (s)",
        "pressure (psi)",
        "object mass (kg)",
        "success (%)",
        "SNS",
        "baseline",
        "open loop",
        "approach",
        "Figure 5: grasping",
    ] {
        // plotters writes each text element's content on its own line.
        let element = format!("\n{text}\n</text>");
        assert!(svg.contains(&element), "SVG lacks text {text:?}");
    }
    // Two bands share "hold": one legend entry, not two.
    assert_eq!(svg.matches("\nhold\n</text>").count(), 1);
}

#[test]
fn degenerate_panels_render_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let mut single = Panel::new("one point", "x (m)", "y (N)");
    single.series =
        vec![Series::new("p", vec![(1.0, 2.0)], SeriesStyle::LineMarkers).with_y_err(vec![])];
    let mut empty = Panel::new("", "", "");
    empty.series = vec![
        Series::new("empty", vec![], SeriesStyle::Line),
        Series::new(
            "all NaN",
            vec![(f64::NAN, 1.0), (2.0, f64::INFINITY)],
            SeriesStyle::Markers,
        )
        .with_y_err(vec![f64::NAN, -1.0]),
    ];
    empty.bands = vec![Band {
        x0: 5.0,
        x1: 5.0,
        label: "zero width".into(),
        color: 9,
    }];
    let mut flat = Panel::new("bad range", "x", "y");
    flat.x_range = Some((3.0, 3.0));
    flat.y_range = Some((f64::NAN, 1.0));
    let fig = Figure {
        title: None,
        panels: vec![single, empty, flat],
        cols: 2,
        panel_size: (300, 200),
        legend: Vec::new(),
    };
    fig.render(&dir.path().join("degenerate")).unwrap();
    assert_eq!(fig.canvas_size(), (600, 400));

    let nothing = Figure {
        cols: 0,
        ..Figure::default()
    };
    nothing.render(&dir.path().join("nothing")).unwrap();
    assert!(dir.path().join("nothing.png").exists());
}

#[test]
fn zero_sized_canvas_is_a_plot_error_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zero.png");
    let fig = Figure {
        panel_size: (0, 100),
        ..two_panel_figure()
    };
    match fig.render_png(&path) {
        Err(ReportError::Plot { path: p, .. }) => assert_eq!(p, path),
        other => panic!("expected ReportError::Plot, got {other:?}"),
    }
    assert!(!path.exists());
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn write_atomic_replaces_the_file_and_leaves_no_temp_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("result.txt");
    write_atomic(&path, b"first version, longer than the second").unwrap();
    write_atomic(&path, b"second").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"second");
    assert_eq!(names_in(dir.path()), vec!["result.txt"]);
}

#[test]
fn write_into_an_unwritable_location_is_an_io_error_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    // A regular file as the "directory": fails even for root, unlike chmod.
    let not_a_dir = dir.path().join("plain_file");
    fs::write(&not_a_dir, b"x").unwrap();
    let path = not_a_dir.join("out.json");
    let err = write_json_atomic(&path, &[1, 2, 3]).unwrap_err();
    match &err {
        ReportError::Io { path: p, .. } => assert_eq!(p, &path),
        other => panic!("expected ReportError::Io, got {other:?}"),
    }
    assert!(err.to_string().contains(&*path.to_string_lossy()));

    let missing = dir.path().join("missing_dir").join("fig.png");
    let err = two_panel_figure().render_png(&missing).unwrap_err();
    assert!(
        matches!(&err, ReportError::Io { path: p, .. } if p == &missing),
        "{err:?}"
    );
    assert_eq!(names_in(dir.path()), vec!["plain_file"]);
}

#[test]
fn csv_and_json_writers_produce_the_expected_text() {
    #[derive(serde::Serialize)]
    struct Row {
        trial: u32,
        force_n: f64,
    }
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trials.csv");
    write_csv_atomic(
        &csv,
        &[
            Row {
                trial: 1,
                force_n: 2.5,
            },
            Row {
                trial: 2,
                force_n: 3.0,
            },
        ],
    )
    .unwrap();
    assert_eq!(
        fs::read_to_string(&csv).unwrap(),
        "trial,force_n\n1,2.5\n2,3.0\n"
    );

    let json = dir.path().join("summary.json");
    write_json_atomic(&json, &serde_json::json!({ "trials": 2 })).unwrap();
    assert_eq!(
        fs::read_to_string(&json).unwrap(),
        "{\n  \"trials\": 2\n}\n"
    );
}

/// An sRGB channel (0-255) in linear light (0-1).
fn linear(v: f64) -> f64 {
    let v = v / 255.0;
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// CIELAB (D65) of an sRGB colour.
fn lab(c: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = c.map(linear);
    let x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047;
    let y = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    let z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883;
    let f = |t: f64| {
        if t > 0.008856 {
            t.cbrt()
        } else {
            7.787 * t + 16.0 / 116.0
        }
    };
    let (fx, fy, fz) = (f(x), f(y), f(z));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// `c` as seen with a full-severity colour-vision deficiency (Machado,
/// Oliveira & Fernandes 2009 matrices, applied in linear RGB).
fn simulate_cvd(c: [f64; 3], m: &[[f64; 3]; 3]) -> [f64; 3] {
    let gamma = |v: f64| {
        let v = v.clamp(0.0, 1.0);
        255.0
            * if v <= 0.0031308 {
                12.92 * v
            } else {
                1.055 * v.powf(1.0 / 2.4) - 0.055
            }
    };
    let l = c.map(linear);
    std::array::from_fn(|i| gamma(m[i][0] * l[0] + m[i][1] * l[1] + m[i][2] * l[2]))
}

fn delta_e(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (a, b) = (lab(a), lab(b));
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn rgb(c: report::plot::RGBColor) -> [f64; 3] {
    [f64::from(c.0), f64::from(c.1), f64::from(c.2)]
}

#[test]
fn the_eight_band_colours_are_distinct_also_to_colour_blind_eyes_and_keep_lines_legible() {
    use report::plot::BAND_PALETTE;
    const PROTAN: [[f64; 3]; 3] = [
        [0.152286, 1.052583, -0.204868],
        [0.114503, 0.786281, 0.099216],
        [-0.003882, -0.048116, 1.051998],
    ];
    const DEUTAN: [[f64; 3]; 3] = [
        [0.367322, 0.860646, -0.227968],
        [0.280085, 0.672501, 0.047413],
        [-0.011820, 0.042940, 0.968881],
    ];
    const TRITAN: [[f64; 3]; 3] = [
        [1.255528, -0.076749, -0.178779],
        [-0.078411, 0.930809, 0.147602],
        [0.004733, 0.691367, 0.303900],
    ];
    let bands: Vec<[f64; 3]> = BAND_PALETTE.iter().map(|&c| rgb(c)).collect();
    let min_pair = |see: &dyn Fn([f64; 3]) -> [f64; 3]| {
        let mut min = f64::INFINITY;
        for i in 0..bands.len() {
            for j in i + 1..bands.len() {
                min = min.min(delta_e(see(bands[i]), see(bands[j])));
            }
        }
        min
    };
    let normal = min_pair(&|c| c);
    assert!(
        normal >= 21.0,
        "two band colours differ by only {normal:.1}"
    );
    for (name, m) in [("protan", PROTAN), ("deutan", DEUTAN), ("tritan", TRITAN)] {
        let d = min_pair(&|c| simulate_cvd(c, &m));
        assert!(d >= 13.0, "{name}: two band colours differ by only {d:.1}");
    }
    // Light enough to sit behind the lines, and apart from each line colour.
    for (i, &b) in bands.iter().enumerate() {
        assert!(lab(b)[0] >= 79.0, "band {i} is dark: L* {:.1}", lab(b)[0]);
        for line in [rgb(PALETTE[0]), rgb(PALETTE[1]), rgb(PALETTE[2]), [0.0; 3]] {
            let d = delta_e(b, line);
            assert!(d >= 32.0, "band {i} is {d:.1} from a line colour");
        }
    }
}

#[test]
fn a_long_title_wraps_to_the_canvas_and_every_line_is_drawn() {
    let long = "Sweep of k: 3 repetitions x 11 groups x 20 objects, seed 1, \
                k = 0, 2, 4, 8, 16, tau_grasp = 1.5, 3.3, 5, noise=0.001 m, \
                object_friction=0.3, shard 2/4";
    let fig = Figure {
        title: Some(long.into()),
        ..two_panel_figure()
    };
    let lines = fig.title_lines();
    assert!(lines.len() >= 2, "{lines:?}");
    assert_eq!(lines.join(" "), long, "wrapping loses or adds nothing");
    let width = 2.0 * 640.0;
    for l in &lines {
        let w = report::plot::text_width(l, f64::from(report::plot::TITLE_FONT_PX));
        assert!(w <= width - 24.0, "{l:?} is {w} px wide");
    }
    let (_, h) = fig.canvas_size();
    let extra = report::plot::TITLE_LINE_HEIGHT * (lines.len() as u32 - 1);
    assert_eq!(h, 420 + TITLE_HEIGHT + extra);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.svg");
    fig.render_svg(&path).unwrap();
    let svg = fs::read_to_string(&path).unwrap();
    for l in &lines {
        assert!(svg.contains(&format!("\n{l}\n</text>")), "SVG lacks {l:?}");
    }
    // `; ` is the preferred break when both halves fit.
    let two = "modulated control, 0.500 kg box, seed 0, default parameters; \
               success: placed at 8.8 s, 2 grasp attempts";
    let lines = report::plot::wrap_text(two, 26.0, 900.0);
    assert_eq!(
        lines,
        [
            "modulated control, 0.500 kg box, seed 0, default parameters;",
            "success: placed at 8.8 s, 2 grasp attempts"
        ]
    );
    // A short title stays on one line.
    assert_eq!(two_panel_figure().title_lines(), ["Figure 5: grasping"]);
}

#[test]
fn counts_take_the_noun_in_its_number() {
    use report::plot::counted;
    assert_eq!(counted(1u32, "repetition", "repetitions"), "1 repetition");
    assert_eq!(counted(3u32, "repetition", "repetitions"), "3 repetitions");
    assert_eq!(counted(0u32, "trial", "trials"), "0 trials");
}

#[test]
fn a_journal_cuts_a_partial_last_line_and_a_live_lock_is_refused() {
    use report::journal::Journal;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.csv");
    let head = ["a".to_string(), "b".to_string()];
    let mut j = Journal::open(&path, &head).unwrap();
    j.append(&["1".into(), "x,y".into()]).unwrap();
    drop(j);
    // A write cut short by a kill: no newline.
    let mut bytes = fs::read(&path).unwrap();
    bytes.extend_from_slice(b"2,half");
    fs::write(&path, &bytes).unwrap();
    let mut j = Journal::open(&path, &head).unwrap();
    j.append(&["3".into(), "z".into()]).unwrap();
    assert_eq!(fs::read_to_string(&path).unwrap(), "a,b\n1,\"x,y\"\n3,z\n");
    // The lock: held by this process, then by a live other one (pid 1).
    let lock = report::lock::FolderLock::acquire(dir.path()).unwrap();
    assert!(dir.path().join(report::lock::LOCK).exists());
    drop(lock);
    assert!(!dir.path().join(report::lock::LOCK).exists());
    fs::write(dir.path().join(report::lock::LOCK), "1\n").unwrap();
    let e = report::lock::FolderLock::acquire(dir.path()).unwrap_err();
    assert!(
        matches!(e, report::ReportError::Locked { pid: 1, .. }),
        "{e}"
    );
}
