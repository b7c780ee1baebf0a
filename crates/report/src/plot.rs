//! A small declarative chart layer over `plotters` for the paper's figures.
//!
//! Describe a [`Figure`] as plain data — a grid of [`Panel`]s, each with
//! [`Series`] (lines and/or markers, optional SEM whiskers) and [`Band`]s
//! (vertical shaded spans, e.g. the phases of a grasp) — then render it to PNG
//! and/or SVG. Axis labels are printed exactly as given, so put the units in
//! them (`"time (s)"`, `"pressure (psi)"`).
//!
//! Text is drawn with the Ubuntu Light font shipped inside the
//! `epaint_default_fonts` crate, registered with plotters' `ab_glyph` font
//! table under the family name [`FONT_FAMILY`]; no system font is needed.
//! PNG glyphs are placed by our own rasteriser (see `raster`), because
//! plotters 0.3.7 drops glyph side bearings.
//!
//! This is not a general plotting library: there is one axis type (linear
//! `f64`), one legend per panel (in the corner with the fewest data points)
//! and a fixed visual style.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::ImageEncoder;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};
/// The colour type of [`Polygon`] fills and strokes and of [`PALETTE`].
pub use plotters::style::RGBColor;

use crate::files::write_atomic;
use crate::ReportError;

pub mod graph;
mod raster;
pub use raster::text_width;

/// The font family every text element uses. The Ubuntu Light bytes are
/// registered under plotters' generic name, so plotters' own defaults (which
/// ask for `"sans-serif"`) also find a font, and SVG viewers that lack Ubuntu
/// fall back to their own sans-serif face.
pub const FONT_FAMILY: &str = "sans-serif";

/// Height (px) of the strip above the panels that holds a one-line
/// [`Figure::title`]; each further line (see [`Figure::title_lines`]) adds
/// [`TITLE_LINE_HEIGHT`].
pub const TITLE_HEIGHT: u32 = 44;

/// Height (px) of each title line after the first.
pub const TITLE_LINE_HEIGHT: u32 = 32;

/// Font size (px) of the figure title.
pub const TITLE_FONT_PX: u32 = 28;

/// Font size (px) of panel titles; a title wider than its panel is set
/// smaller, down to [`MIN_CAPTION_FONT_PX`].
pub const CAPTION_FONT_PX: u32 = 24;

/// The smallest font size (px) a panel title is shrunk to.
pub const MIN_CAPTION_FONT_PX: u32 = 16;

/// Font size (px) of tick labels. With [`AXIS_FONT_PX`] and
/// [`LEGEND_FONT_PX`] chosen so a 1280 px wide two-panel figure printed
/// 17 cm wide (a journal's full width) sets tick labels at about 6.8 pt,
/// and shown on a 1280 px slide at 18 px.
pub const TICK_FONT_PX: u32 = 18;

/// Font size (px) of axis descriptions.
pub const AXIS_FONT_PX: u32 = 20;

/// Font size (px) of legend entries (in panels and in the figure legend).
pub const LEGEND_FONT_PX: u32 = 17;

/// Height (px) of each row of the strip above the panels that holds the
/// figure legend ([`Figure::legend`] and any shared series).
pub const LEGEND_HEIGHT: u32 = 36;

/// Series colours: the Okabe–Ito colour-blind-safe palette, reordered so the
/// first colours are the most distinct on white (yellow last).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
    RGBColor(0xF0, 0xE4, 0x42), // yellow
];

/// Band colours (e.g. the eight phases of a grasp): light tints (CIELAB
/// L* at least 79) chosen by search so that every pair differs by a CIE76
/// colour difference of at least 21 in normal vision and at least 13 under
/// simulated protanopia, deuteranopia and tritanopia (Machado et al. 2009,
/// full severity), and each stays at least 32 from black and from the
/// first three [`PALETTE`] colours, so lines drawn over a band stay
/// legible. Opaque, so the PNG and SVG look the same. The tests check
/// these bounds.
pub const BAND_PALETTE: [RGBColor; 8] = [
    RGBColor(0xDD, 0xEE, 0xDD), // pale grey-green
    RGBColor(0xFF, 0xEE, 0x99), // pale yellow
    RGBColor(0x88, 0xCC, 0xFF), // light blue
    RGBColor(0xDD, 0xBB, 0xCC), // mauve
    RGBColor(0xBB, 0xFF, 0xBB), // mint
    RGBColor(0xEE, 0xBB, 0x77), // apricot
    RGBColor(0x77, 0xEE, 0xFF), // aqua
    RGBColor(0xBB, 0xCC, 0x99), // sage
];

/// `n` and the noun in its number for figure and table text: `1 object`,
/// `3 repetitions`, `0 trials`.
pub fn counted(n: impl Into<u64>, singular: &str, plural: &str) -> String {
    let n: u64 = n.into();
    format!("{n} {}", if n == 1 { singular } else { plural })
}

/// The colour of the `i`-th series of a panel (wraps after 8).
pub fn series_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The shading colour for a band with colour index `i` (wraps after 8).
pub fn band_color(i: usize) -> RGBColor {
    BAND_PALETTE[i % BAND_PALETTE.len()]
}

/// How a series' points are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A 2 px line through the points; a non-finite point breaks the line.
    #[default]
    Line,
    /// A line with a filled circle at each point.
    LineMarkers,
    /// Filled circles only.
    Markers,
    /// A 2 px dashed line (10 px dashes), to tell overlapping lines apart.
    Dashed,
    /// A 2 px dotted line (3 px dots), to tell overlapping lines apart.
    Dotted,
}

/// One data series of a panel. Its colour is its index in [`Panel::series`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend text; an empty label gets no legend entry.
    pub label: String,
    /// `(x, y)` in the panel's axis units; points with a non-finite
    /// coordinate are skipped.
    pub points: Vec<(f64, f64)>,
    /// Half-length of a vertical error bar (e.g. the SEM) per point, in y
    /// units. Extra or missing entries are ignored; non-finite or negative
    /// entries draw no bar.
    pub y_err: Option<Vec<f64>>,
    pub style: SeriesStyle,
}

impl Series {
    /// A series without error bars.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Self {
            label: label.into(),
            points,
            y_err: None,
            style,
        }
    }

    /// Adds vertical error bars of half-length `y_err[i]` at point `i`.
    pub fn with_y_err(mut self, y_err: Vec<f64>) -> Self {
        self.y_err = Some(y_err);
        self
    }
}

/// A vertical shaded span from `x0` to `x1` (x units) over the full y range.
/// Bands with the same label get one legend entry, in the colour of the first
/// such band; give them the same `color` so the shading matches the legend.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Band {
    pub x0: f64,
    pub x1: f64,
    /// Legend text; an empty label gets no legend entry.
    pub label: String,
    /// Index into [`BAND_PALETTE`] (wraps after 8).
    pub color: usize,
}

/// One chart: title, axis labels (with units), series and bands.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    /// Fixed x range; `None` fits the data and bands with a 5 % margin.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data and error bars with a 5 % margin.
    pub y_range: Option<(f64, f64)>,
    /// Filled polygons in axis units, drawn in order after the bands (e.g.
    /// the projected faces of a 3D scene, back to front).
    pub polygons: Vec<Polygon>,
    /// Draw no axes, grid or tick labels (for pictures such as scene snapshots).
    pub hide_axes: bool,
    /// Label only whole x values (counts such as attempt numbers).
    pub x_integer: bool,
}

/// A filled polygon with an outline, in a panel's axis units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygon {
    pub points: Vec<(f64, f64)>,
    pub fill: RGBColor,
    /// Outline colour; `None` draws no outline.
    pub stroke: Option<RGBColor>,
}

impl Panel {
    /// An empty panel with the given title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }
}

/// Panels laid out row by row in a grid of `cols` columns.
///
/// The canvas is `cols * panel_size.0` px wide and
/// `rows * panel_size.1` px tall (plus [`TITLE_HEIGHT`] when there is a
/// title), where `rows = ceil(panels / cols)`, at least 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub title: Option<String>,
    pub panels: Vec<Panel>,
    /// Grid columns; 0 is treated as 1.
    pub cols: usize,
    /// Size of one panel cell in px (width, height).
    pub panel_size: (u32, u32),
    /// One legend for the whole figure, in a strip under the title (outside
    /// every panel): `(label, band colour index)` swatches, e.g. the phases
    /// shading every panel. Give those bands empty labels.
    pub legend: Vec<(String, usize)>,
}

impl Default for Figure {
    fn default() -> Self {
        Self {
            title: None,
            panels: Vec::new(),
            cols: 1,
            panel_size: (640, 420),
            legend: Vec::new(),
        }
    }
}

impl Figure {
    /// `(rows, cols)` of the panel grid, each at least 1.
    pub fn grid(&self) -> (usize, usize) {
        let cols = self.cols.max(1);
        (self.panels.len().div_ceil(cols).max(1), cols)
    }

    /// Canvas size in px (width, height), saturating on overflow.
    pub fn canvas_size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        let to_u32 = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        let title = self.title_height() + self.legend_height();
        (
            self.panel_size.0.saturating_mul(to_u32(cols)),
            self.panel_size
                .1
                .saturating_mul(to_u32(rows))
                .saturating_add(title),
        )
    }

    /// The title broken into lines at clause boundaries (after `, `, `; `
    /// or `: `, else between words) so each fits the canvas width with a
    /// margin, at [`TITLE_FONT_PX`]; empty without a title.
    pub fn title_lines(&self) -> Vec<String> {
        let Some(title) = &self.title else {
            return Vec::new();
        };
        let (_, cols) = self.grid();
        let width = f64::from(self.panel_size.0) * cols as f64;
        // 8 % spare: SVG viewers may substitute a wider sans-serif face.
        wrap_text(title, f64::from(TITLE_FONT_PX), 0.92 * width - 24.0)
    }

    /// Height (px) of the title strip: 0 without a title, else
    /// [`TITLE_HEIGHT`] plus [`TITLE_LINE_HEIGHT`] per line after the first.
    pub fn title_height(&self) -> u32 {
        match self.title_lines().len() {
            0 => 0,
            n => TITLE_HEIGHT + TITLE_LINE_HEIGHT * (n as u32 - 1),
        }
    }

    /// The labels of the series that every panel shares: with two or more
    /// panels that each label the same series (at least two, at the same
    /// indices, so in the same colours), those go into one legend strip
    /// over the figure, beside [`Figure::legend`], and the panels draw no
    /// series legend of their own, so no legend covers data.
    pub fn shared_series_labels(&self) -> Vec<String> {
        let labelled = |p: &Panel| -> Vec<(usize, String)> {
            p.series
                .iter()
                .enumerate()
                .filter(|(_, s)| !s.label.is_empty())
                .map(|(i, s)| (i, s.label.clone()))
                .collect()
        };
        let Some(first) = self.panels.first().map(labelled) else {
            return Vec::new();
        };
        let shared = self.panels.len() >= 2
            && first.len() >= 2
            && self.panels.iter().all(|p| labelled(p) == first);
        if shared {
            first.into_iter().map(|(_, l)| l).collect()
        } else {
            Vec::new()
        }
    }

    /// The figure legend's entries: [`Figure::legend`]'s band swatches, then
    /// the shared series ([`Figure::shared_series_labels`]).
    fn legend_entries(&self) -> Vec<(String, Key)> {
        let mut entries: Vec<(String, Key)> = self
            .legend
            .iter()
            .map(|(l, c)| (l.clone(), Key::Band(*c)))
            .collect();
        if let Some(panel) = self.panels.first() {
            let shared = self.shared_series_labels();
            for (i, s) in panel.series.iter().enumerate() {
                if !shared.is_empty() && !s.label.is_empty() {
                    entries.push((s.label.clone(), Key::Series(series_color(i), s.style)));
                }
            }
        }
        entries
    }

    /// The figure legend's entries in rows that fit the canvas width.
    fn legend_rows(&self) -> Vec<Vec<(String, Key)>> {
        let width = f64::from(self.canvas_width()) - 16.0;
        let mut rows: Vec<Vec<(String, Key)>> = Vec::new();
        let mut used = 0.0;
        for entry in self.legend_entries() {
            let w = entry_width(&entry);
            match rows.last_mut() {
                Some(row) if used + LEGEND_SPACING + w <= width => {
                    used += LEGEND_SPACING + w;
                    row.push(entry);
                }
                _ => {
                    used = w;
                    rows.push(vec![entry]);
                }
            }
        }
        rows
    }

    /// Height (px) of the figure legend: [`LEGEND_HEIGHT`] per row, 0 without one.
    pub fn legend_height(&self) -> u32 {
        LEGEND_HEIGHT * self.legend_rows().len() as u32
    }

    fn canvas_width(&self) -> u32 {
        let (_, cols) = self.grid();
        self.panel_size
            .0
            .saturating_mul(u32::try_from(cols).unwrap_or(u32::MAX))
    }

    /// Renders to a PNG file at `path`, written atomically.
    pub fn render_png(&self, path: &Path) -> Result<(), ReportError> {
        let err = |message: String| ReportError::Plot {
            path: path.to_path_buf(),
            message,
        };
        let (w, h) = self.checked_size().map_err(err)?;
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = raster::PngBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root).map_err(err)?;
        }
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, w, h, image::ColorType::Rgb8)
            .map_err(|e| err(format!("PNG encoding failed: {e}")))?;
        write_atomic(path, &png)
    }

    /// Renders to an SVG file at `path`, written atomically. Text stays text
    /// (`<text font-family="sans-serif">`).
    pub fn render_svg(&self, path: &Path) -> Result<(), ReportError> {
        let err = |message: String| ReportError::Plot {
            path: path.to_path_buf(),
            message,
        };
        let size = self.checked_size().map_err(err)?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            self.draw(&root).map_err(err)?;
        }
        write_atomic(path, svg.as_bytes())
    }

    /// Renders `<stem>.png` and `<stem>.svg` (the suffixes are appended, so a
    /// stem like `fig3.v2` keeps its dot).
    pub fn render(&self, stem: &Path) -> Result<(), ReportError> {
        self.render_png(&with_suffix(stem, ".png"))?;
        self.render_svg(&with_suffix(stem, ".svg"))
    }

    fn checked_size(&self) -> Result<(u32, u32), String> {
        let (w, h) = self.canvas_size();
        // Keep the RGB buffer well inside memory and the backends' i32 maths.
        const MAX_SIDE: u32 = 1 << 14;
        if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
            return Err(format!(
                "canvas {w}x{h} px is empty or larger than {MAX_SIDE} px a side"
            ));
        }
        Ok((w, h))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        ensure_font()?;
        let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(fail)?;
        let lines = self.title_lines();
        let body = if lines.is_empty() {
            root.clone()
        } else {
            let (top, body) = root.split_vertically(self.title_height());
            let (w, _) = top.dim_in_pixel();
            let style = TextStyle::from((FONT_FAMILY, TITLE_FONT_PX).into_font())
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            for (i, line) in lines.iter().enumerate() {
                let y = (TITLE_HEIGHT / 2 + TITLE_LINE_HEIGHT * i as u32) as i32;
                top.draw_text(line, &style, (w as i32 / 2, y))
                    .map_err(fail)?;
            }
            body
        };
        let rows = self.legend_rows();
        let body = if rows.is_empty() {
            body
        } else {
            let (strip, rest) = body.split_vertically(self.legend_height());
            for (i, row) in rows.iter().enumerate() {
                let y = (LEGEND_HEIGHT / 2 + LEGEND_HEIGHT * i as u32) as i32;
                draw_legend_row(&strip, row, y).map_err(fail)?;
            }
            rest
        };
        let panel_legends = self.shared_series_labels().is_empty();
        let cells = body.split_evenly(self.grid());
        for (cell, panel) in cells.iter().zip(&self.panels) {
            draw_panel(cell, panel, panel_legends).map_err(fail)?;
        }
        root.present().map_err(fail)
    }
}

/// What a figure-legend entry shows before its label.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Key {
    /// A swatch of [`band_color`] `i`.
    Band(usize),
    /// A short stretch of a series as drawn: colour and style.
    Series(RGBColor, SeriesStyle),
}

/// Width (px) of a series' legend key, the gap after a key and between entries.
const LEGEND_KEY: f64 = 28.0;
const LEGEND_GAP: f64 = 6.0;
const LEGEND_SPACING: f64 = 14.0;

/// Width (px) of the key of a legend entry: a band swatch is narrower.
fn key_width(key: &Key) -> f64 {
    match key {
        Key::Band(_) => 18.0,
        Key::Series(..) => LEGEND_KEY,
    }
}

/// Width (px) of a figure-legend entry.
fn entry_width((label, key): &(String, Key)) -> f64 {
    key_width(key) + LEGEND_GAP + text_width(label, f64::from(LEGEND_FONT_PX))
}

/// One row of figure-legend entries, centred, at height `y` of `strip`.
fn draw_legend_row<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    entries: &[(String, Key)],
    y: i32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (w, _) = strip.dim_in_pixel();
    let style = TextStyle::from((FONT_FAMILY, LEGEND_FONT_PX).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let widths: Vec<f64> = entries.iter().map(entry_width).collect();
    let total = widths.iter().sum::<f64>() + LEGEND_SPACING * (entries.len().max(1) - 1) as f64;
    let mut x = ((f64::from(w) - total) / 2.0).max(4.0);
    for ((label, key), width) in entries.iter().zip(widths) {
        let x0 = x.round() as i32;
        let key_w = key_width(key) as i32;
        match *key {
            Key::Band(c) => {
                let rect = [(x0, y - 8), (x0 + key_w, y + 8)];
                strip.draw(&Rectangle::new(rect, band_color(c).filled()))?;
                let edge = RGBColor(0x99, 0x99, 0x99).stroke_width(1);
                strip.draw(&Rectangle::new(rect, edge))?;
            }
            Key::Series(color, series_style) => {
                let stroke = color.stroke_width(2);
                for (a, b) in key_segments(series_style) {
                    strip.draw(&PathElement::new(vec![(x0 + a, y), (x0 + b, y)], stroke))?;
                }
                if matches!(
                    series_style,
                    SeriesStyle::LineMarkers | SeriesStyle::Markers
                ) {
                    let dot = Circle::new((x0 + key_w / 2, y), MARKER_RADIUS_PX, color.filled());
                    strip.draw(&dot)?;
                }
            }
        }
        strip.draw_text(label, &style, (x0 + key_w + LEGEND_GAP as i32, y))?;
        x += width + LEGEND_SPACING;
    }
    Ok(())
}

/// The drawn stretches `(from, to)` px of a 28 px legend key in `style`.
fn key_segments(style: SeriesStyle) -> Vec<(i32, i32)> {
    match style {
        SeriesStyle::Markers => Vec::new(),
        SeriesStyle::Dashed => vec![(0, 10), (16, 28)],
        SeriesStyle::Dotted => vec![(0, 3), (7, 10), (14, 17), (21, 24)],
        SeriesStyle::Line | SeriesStyle::LineMarkers => vec![(0, 28)],
    }
}

/// `text` broken into lines no wider than `max_width` px at `size` px:
/// at `; ` if every such part fits a line, else greedily by clauses (each
/// ending in `, `, `; ` or `: `), a clause wider than a line by words; a
/// single word wider than a line gets a line of its own.
pub fn wrap_text(text: &str, size: f64, max_width: f64) -> Vec<String> {
    let fits = |s: &str| raster::text_width(s, size) <= max_width;
    if fits(text) {
        return vec![text.to_string()];
    }
    let major = split_keep(text, &["; "]);
    if major.len() > 1 && major.iter().all(|m| fits(m.trim_end())) {
        return fill_lines(major, &fits);
    }
    let mut pieces: Vec<String> = Vec::new();
    for clause in split_keep(text, &[", ", "; ", ": "]) {
        if fits(clause.trim_end()) {
            pieces.push(clause);
        } else {
            pieces.extend(split_keep(&clause, &[" "]));
        }
    }
    fill_lines(pieces, &fits)
}

/// `pieces` joined greedily into lines that `fits` accepts.
fn fill_lines(pieces: Vec<String>, fits: &dyn Fn(&str) -> bool) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for piece in pieces {
        let candidate = format!("{line}{piece}");
        if line.is_empty() || fits(candidate.trim_end()) {
            line = candidate;
        } else {
            lines.push(line.trim_end().to_string());
            line = piece;
        }
    }
    if !line.trim().is_empty() || lines.is_empty() {
        lines.push(line.trim_end().to_string());
    }
    lines
}

/// `text` split after each occurrence of any of `seps` (kept on the left piece).
fn split_keep(text: &str, seps: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while i < text.len() {
        match seps.iter().find(|s| text[i..].starts_with(**s)) {
            Some(sep) => {
                i += sep.len();
                out.push(text[start..i].to_string());
                start = i;
            }
            None => i += text[i..].chars().next().map_or(1, char::len_utf8),
        }
    }
    if start < text.len() {
        out.push(text[start..].to_string());
    }
    out
}

/// The largest font size from `size` down to [`MIN_CAPTION_FONT_PX`] at
/// which `text` fits `max_width` px.
fn fitted_size(text: &str, size: u32, max_width: f64) -> u32 {
    (MIN_CAPTION_FONT_PX..=size)
        .rev()
        .find(|&s| raster::text_width(text, f64::from(s)) <= max_width)
        .unwrap_or(MIN_CAPTION_FONT_PX)
}

fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s = OsString::from(stem.as_os_str());
    s.push(suffix);
    PathBuf::from(s)
}

/// Registers the shipped font once per process.
fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(
            FONT_FAMILY,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the bundled Ubuntu Light font could not be parsed".to_string())
    }
}

/// A range covering the finite `values` with a 5 % margin each side; a
/// single value gets ±max(5 % of it, 0.5); no value gives (0, 1).
fn auto_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        (0.05 * lo.abs()).max(0.5)
    };
    (lo - pad, hi + pad)
}

/// A usable user range: ordered, finite and of non-zero width.
fn fixed_range((a, b): (f64, f64)) -> (f64, f64) {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    if lo.is_finite() && hi.is_finite() && hi > lo {
        (lo, hi)
    } else {
        auto_range([a, b].into_iter())
    }
}

fn finite(&(x, y): &(f64, f64)) -> bool {
    x.is_finite() && y.is_finite()
}

/// Maximal runs of consecutive finite points, so lines break at NaNs.
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|p| !finite(p))
        .filter(|run| !run.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

/// Maps a point in axis units to unrounded pixel coordinates.
type ToPixel<'a> = dyn Fn(&(f64, f64)) -> (f64, f64) + 'a;

/// `run` thinned to vertices at least 1 px apart (in pixels, by `to_px`;
/// the last point is kept) and cut into pieces at each vertex where the
/// line turns by more than 60 degrees; the pieces share those vertices.
/// plotters mitres the joins of a 2 px polyline, and a sharp turn or a
/// sub-pixel zigzag (a force rising from 0 within one step) would
/// otherwise grow a spike past the corner, even below the axis.
fn split_at_corners(run: &[(f64, f64)], to_px: &ToPixel<'_>) -> Vec<Vec<(f64, f64)>> {
    let mut kept: Vec<((f64, f64), (f64, f64))> = Vec::new();
    for (i, p) in run.iter().enumerate() {
        let q = to_px(p);
        let far = kept
            .last()
            .is_none_or(|&(_, k)| (q.0 - k.0).hypot(q.1 - k.1) >= 1.0);
        if far || i + 1 == run.len() {
            kept.push((*p, q));
        }
    }
    let mut pieces = vec![Vec::new()];
    let mut heading: Option<(f64, f64)> = None;
    for (i, &(p, q)) in kept.iter().enumerate() {
        if let Some(piece) = pieces.last_mut() {
            piece.push(p);
        }
        let Some(&(_, next)) = kept.get(i + 1) else {
            break;
        };
        let d = (next.0 - q.0, next.1 - q.1);
        let len = d.0.hypot(d.1).max(1e-12);
        let d = (d.0 / len, d.1 / len);
        // cos 60 degrees = 0.5
        if heading.is_some_and(|h| h.0 * d.0 + h.1 * d.1 < 0.5) {
            pieces.push(vec![p]);
        }
        heading = Some(d);
    }
    pieces.retain(|piece| piece.len() >= 2 || run.len() == 1);
    pieces
}

/// `(x, y, half_length)` of each drawable error bar of `s`.
fn error_bars(s: &Series) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    let errs = s.y_err.as_deref().unwrap_or(&[]);
    s.points
        .iter()
        .zip(errs)
        .filter(|(p, e)| finite(p) && e.is_finite() && **e >= 0.0)
        .map(|(&(x, y), &e)| (x, y, e))
}

fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let x = panel.x_range.map(fixed_range).unwrap_or_else(|| {
        let data = panel.series.iter().flat_map(|s| &s.points).map(|p| p.0);
        let bands = panel.bands.iter().flat_map(|b| [b.x0, b.x1]);
        auto_range(data.chain(bands))
    });
    let y = panel.y_range.map(fixed_range).unwrap_or_else(|| {
        let data = panel.series.iter().flat_map(|s| &s.points).map(|p| p.1);
        let bars = panel
            .series
            .iter()
            .flat_map(error_bars)
            .flat_map(|(_, y, e)| [y - e, y + e]);
        auto_range(data.chain(bars))
    });
    (x, y)
}

/// The plot corner with the fewest data points under where the legend would
/// sit (a box of roughly 45 % x 40 % of the plot), preferring upper right,
/// then upper left, lower right, lower left on ties.
fn legend_corner(panel: &Panel, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    let fractions: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|s| &s.points)
        .filter(|p| finite(p))
        .map(|&(x, y)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0)))
        .filter(|&(fx, fy)| (0.0..=1.0).contains(&fx) && (0.0..=1.0).contains(&fy))
        .collect();
    let crowd = |right: bool, upper: bool| {
        let in_x = |fx: f64| if right { fx > 0.55 } else { fx < 0.45 };
        let in_y = |fy: f64| if upper { fy > 0.6 } else { fy < 0.4 };
        fractions
            .iter()
            .filter(|&&(fx, fy)| in_x(fx) && in_y(fy))
            .count()
    };
    let corners = [(true, true), (false, true), (true, false), (false, false)];
    let mut best = (0, usize::MAX);
    for (i, &(right, upper)) in corners.iter().enumerate() {
        let n = crowd(right, upper);
        if n < best.1 {
            best = (i, n);
        }
    }
    match best.0 {
        0 => SeriesLabelPosition::UpperRight,
        1 => SeriesLabelPosition::UpperLeft,
        2 => SeriesLabelPosition::LowerRight,
        _ => SeriesLabelPosition::LowerLeft,
    }
}

const CAP_HALF_WIDTH_PX: i32 = 4;
const MARKER_RADIUS_PX: i32 = 4;

/// A panel's chart: linear `f64` axes on both sides.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// What drawing on a backend `DB` returns.
type Drawn<T, DB> = Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws `panel` into `area`: bands first, so the grid and the data are
/// drawn over them, then polygons, axes, series and the legend.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    series_legend: bool,
) -> Drawn<(), DB> {
    let (x, y) = panel_ranges(panel);
    let mut builder = ChartBuilder::on(area);
    let (xa, ya) = if panel.hide_axes { (0, 0) } else { (60, 80) };
    builder
        .margin(14)
        .x_label_area_size(xa)
        .y_label_area_size(ya);
    if !panel.title.is_empty() {
        let width = f64::from(area.dim_in_pixel().0);
        let size = fitted_size(&panel.title, CAPTION_FONT_PX, 0.92 * width - 28.0);
        builder.caption(&panel.title, (FONT_FAMILY, size));
    }
    let mut chart = builder.build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    let band_labels = draw_bands(&mut chart, panel, x, y)?;
    draw_polygons(&mut chart, panel)?;
    if !panel.hide_axes {
        draw_mesh(&mut chart, panel, x)?;
    }
    for (i, s) in panel.series.iter().enumerate() {
        draw_series(&mut chart, series_color(i), s, series_legend)?;
    }
    let labelled = panel.series.iter().filter(|s| !s.label.is_empty()).count();
    if (series_legend && labelled > 1) || !band_labels.is_empty() {
        chart
            .configure_series_labels()
            .position(legend_corner(panel, x, y))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(0xAA, 0xAA, 0xAA))
            .label_font((FONT_FAMILY, LEGEND_FONT_PX))
            .legend_area_size(30)
            .margin(8)
            .draw()?;
    }
    Ok(())
}

/// Shades the bands of `panel` clipped to the x range, in colour order (so
/// the legend lists them in, e.g., phase order), and gives each label one
/// legend entry; returns those labels.
fn draw_bands<'a, 'p, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    panel: &'p Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Drawn<Vec<&'p str>, DB> {
    let mut band_labels: Vec<&str> = Vec::new();
    let mut bands: Vec<&Band> = panel.bands.iter().collect();
    bands.sort_by_key(|b| b.color);
    for band in bands {
        let (a, b) = (band.x0.min(band.x1).max(x0), band.x0.max(band.x1).min(x1));
        if !(a.is_finite() && b.is_finite() && a < b) {
            continue;
        }
        let color = band_color(band.color);
        let drawn = chart.draw_series(std::iter::once(Rectangle::new(
            [(a, y0), (b, y1)],
            color.filled(),
        )))?;
        if !band.label.is_empty() && !band_labels.contains(&band.label.as_str()) {
            band_labels.push(&band.label);
            drawn.label(&band.label).legend(move |(x, y)| {
                Rectangle::new([(x, y - 7), (x + 20, y + 7)], color.filled())
            });
        }
    }
    Ok(band_labels)
}

/// Fills the polygons of `panel` in order, each with its outline if any.
fn draw_polygons<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, panel: &Panel) -> Drawn<(), DB> {
    for poly in &panel.polygons {
        chart.draw_series(std::iter::once(plotters::element::Polygon::new(
            poly.points.clone(),
            poly.fill.filled(),
        )))?;
        if let Some(c) = poly.stroke {
            let mut ring = poly.points.clone();
            ring.extend(poly.points.first().copied());
            chart.draw_series(std::iter::once(PathElement::new(ring, c.stroke_width(1))))?;
        }
    }
    Ok(())
}

/// The axes, their labels and the grid; over x range `(x0, x1)`.
fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    panel: &Panel,
    (x0, x1): (f64, f64),
) -> Drawn<(), DB> {
    let whole = |v: &f64| {
        if (v - v.round()).abs() < 1e-9 {
            format!("{}", v.round())
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    if panel.x_integer {
        mesh.x_label_formatter(&whole)
            .x_labels(((x1 - x0).ceil() as usize + 1).clamp(2, 12));
    } else {
        mesh.x_labels(7);
    }
    mesh.x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style((FONT_FAMILY, AXIS_FONT_PX))
        .label_style((FONT_FAMILY, TICK_FONT_PX))
        .bold_line_style(RGBColor(0xDD, 0xDD, 0xDD))
        .light_line_style(TRANSPARENT)
        .y_labels(6)
        .draw()
}

/// Dash pattern `(on, off)` in px of a style; `None` for a solid line.
fn dash(style: SeriesStyle) -> Option<(u32, u32)> {
    match style {
        SeriesStyle::Dashed => Some((10, 6)),
        SeriesStyle::Dotted => Some((3, 4)),
        _ => None,
    }
}

/// Draws series `s` in `color`: error bars with caps, the line (broken at
/// non-finite points), the markers, then (if `legend`) its legend entry.
fn draw_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    color: RGBColor,
    s: &Series,
    legend: bool,
) -> Drawn<(), DB> {
    let stroke = color.stroke_width(2);
    let bar = color.stroke_width(1);
    chart.draw_series(
        error_bars(s).map(|(x, y, e)| PathElement::new(vec![(x, y - e), (x, y + e)], bar)),
    )?;
    for end in [-1.0, 1.0] {
        chart.draw_series(error_bars(s).map(|(x, y, e)| {
            EmptyElement::at((x, y + end * e))
                + PathElement::new(vec![(-CAP_HALF_WIDTH_PX, 0), (CAP_HALF_WIDTH_PX, 0)], bar)
        }))?;
    }
    let (line, markers) = match s.style {
        SeriesStyle::Line | SeriesStyle::Dashed | SeriesStyle::Dotted => (true, false),
        SeriesStyle::LineMarkers => (true, true),
        SeriesStyle::Markers => (false, true),
    };
    if line {
        let runs = finite_runs(&s.points);
        let (px, py) = chart.plotting_area().get_pixel_range();
        let (xr, yr) = (chart.x_range(), chart.y_range());
        // Unrounded pixel coordinates, so slopes are not quantised.
        let to_px = |&(x, y): &(f64, f64)| {
            (
                f64::from(px.start)
                    + (x - xr.start) / (xr.end - xr.start) * f64::from(px.end - px.start),
                f64::from(py.end)
                    - (y - yr.start) / (yr.end - yr.start) * f64::from(py.end - py.start),
            )
        };
        let pieces = runs.iter().flat_map(|run| split_at_corners(run, &to_px));
        for run in pieces.collect::<Vec<_>>() {
            match dash(s.style) {
                Some((on, off)) => {
                    chart.draw_series(DashedLineSeries::new(run, on, off, stroke))?;
                }
                None => {
                    chart.draw_series(LineSeries::new(run, stroke))?;
                }
            }
        }
    }
    if markers {
        chart.draw_series(
            s.points
                .iter()
                .filter(|p| finite(p))
                .map(|&p| Circle::new(p, MARKER_RADIUS_PX, color.filled())),
        )?;
    }
    if legend && !s.label.is_empty() {
        let line_style = if line { stroke } else { TRANSPARENT.into() };
        let dot_style = if markers {
            color.filled()
        } else {
            TRANSPARENT.filled()
        };
        legend_entry(chart, &s.label, line_style, dot_style, dash(s.style))?;
    }
    Ok(())
}

/// A legend entry `label` drawn like its series: a dot in `dot_style` over
/// four segments of `line_style`, solid, dashed or dotted as `dash` says.
/// An empty series carries it, so a series with no drawable point still
/// appears in the legend.
fn legend_entry<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    label: &str,
    line_style: ShapeStyle,
    dot_style: ShapeStyle,
    dash: Option<(u32, u32)>,
) -> Drawn<(), DB> {
    chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
        .label(label)
        .legend(move |(x, y)| {
            let seg: [(i32, i32); 4] = match dash {
                Some((10, _)) => [(0, 9), (15, 24), (15, 24), (15, 24)],
                Some(_) => [(0, 3), (7, 10), (14, 17), (21, 24)],
                None => [(0, 6), (6, 12), (12, 18), (18, 24)],
            };
            let path = |(a, b): (i32, i32)| PathElement::new(vec![(a, 0), (b, 0)], line_style);
            EmptyElement::at((x, y))
                + Circle::new((12, 0), MARKER_RADIUS_PX, dot_style)
                + path(seg[0])
                + path(seg[1])
                + path(seg[2])
                + path(seg[3])
        });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_range_pads_and_handles_degenerate_input() {
        // 0..10 with a 5 % margin: -0.5..10.5.
        assert_eq!(auto_range([0.0, 10.0, f64::NAN].into_iter()), (-0.5, 10.5));
        // One value 2.0: pad max(0.1, 0.5) = 0.5.
        assert_eq!(auto_range([2.0].into_iter()), (1.5, 2.5));
        assert_eq!(auto_range(std::iter::empty()), (0.0, 1.0));
        assert_eq!(fixed_range((3.0, 1.0)), (1.0, 3.0));
        assert_eq!(fixed_range((1.0, 1.0)), (0.5, 1.5));
    }

    #[test]
    fn legend_goes_to_the_emptiest_corner() {
        let mut panel = Panel::new("", "", "");
        // A rising line fills lower left and upper right: upper left is free.
        let points = (0..=10).map(|i| (f64::from(i), f64::from(i))).collect();
        panel.series = vec![Series::new("a", points, SeriesStyle::Line)];
        let pos = legend_corner(&panel, (0.0, 10.0), (0.0, 10.0));
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft));
    }

    #[test]
    fn polylines_are_cut_at_sharp_corners_only() {
        let id = |p: &(f64, f64)| *p;
        // Flat, then straight up: one corner of 90 degrees.
        let run = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 5.0), (2.0, 9.0)];
        let pieces = split_at_corners(&run, &id);
        assert_eq!(pieces, vec![run[..3].to_vec(), run[2..].to_vec()]);
        // A gentle bend (45 degrees) stays one piece; a repeated point and
        // one less than 1 px from the last kept are dropped.
        let run = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.5, 0.1), (2.0, 1.0)];
        assert_eq!(
            split_at_corners(&run, &id),
            vec![vec![(0.0, 0.0), (1.0, 0.0), (2.0, 1.0)]]
        );
    }

    #[test]
    fn lines_break_at_non_finite_points() {
        let runs = finite_runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 4.0)]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 3.0), (3.0, 4.0)]]);
    }
}
