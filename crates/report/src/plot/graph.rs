//! A layered (Sugiyama-style) drawing of a directed graph: nodes in
//! columns from left to right, each column's nodes ordered by barycentre
//! sweeps to reduce crossings, edges as curves whose colour, dash and
//! arrowhead tell their kind apart, and a legend. Plain data in, SVG or PNG
//! out, with the figures' embedded font.
//!
//! The caller assigns every node its column ([`Node::layer`]); this module
//! only orders and places them. It knows nothing of neurons: a network
//! drawing (crate `lab`) maps neurons to nodes and synapses to edges.
//!
//! The layout is our own (about 200 lines) rather than a layout crate's:
//! the layer assignment comes from the caller, so what is left is the
//! ordering within a column and the coordinates, and our boxes, curves and
//! text must go through plotters with the figures' font anyway.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{ensure_font, raster, FONT_FAMILY};
use crate::files::write_atomic;
use crate::ReportError;

/// Font size (px) of node labels.
pub const NODE_FONT_PX: u32 = 22;
/// Font size (px) of column headers.
pub const HEADER_FONT_PX: u32 = 22;
/// Font size (px) of legend entries.
pub const GRAPH_LEGEND_FONT_PX: u32 = 21;
/// Height (px) of a node box.
pub const NODE_HEIGHT: f64 = 32.0;
/// Vertical distance (px) between the centres of neighbouring nodes.
pub const ROW_PITCH: f64 = 42.0;
/// Horizontal gap (px) between the columns' boxes (where the edges run).
pub const COLUMN_GAP: f64 = 72.0;
const MARGIN: f64 = 24.0;
const HEADER_HEIGHT: f64 = 64.0;
const LEGEND_ROW: f64 = 34.0;
const PAD_X: f64 = 8.0;
const HEADER_GREY: RGBColor = RGBColor(0x33, 0x33, 0x33);

/// How an edge ends at its target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrowhead {
    /// A filled triangle (->).
    Triangle,
    /// A bar across the edge (-|).
    Bar,
    /// A filled circle (-o).
    Dot,
}

/// The look of one kind of edge; its legend text is `label`.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeKind {
    pub label: String,
    pub color: RGBColor,
    /// Stroke width (px).
    pub width: u32,
    pub dashed: bool,
    pub head: Arrowhead,
}

/// One node: its label and its column (0 = leftmost).
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub label: String,
    pub layer: usize,
    /// Drawn with a thick outline of this colour (see [`LayeredGraph::outlines`]).
    pub outline: Option<RGBColor>,
    /// Drawn as a rounded "input" tag rather than a box.
    pub source: bool,
}

/// One edge from node index `from` to node index `to`, of kind `kind`
/// (an index into [`LayeredGraph::kinds`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    pub from: usize,
    pub to: usize,
    pub kind: usize,
}

/// A graph to draw in columns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayeredGraph {
    pub title: String,
    /// One header per column (may be empty strings); columns past its end get none.
    pub headers: Vec<String>,
    pub nodes: Vec<Node>,
    pub edges: Vec<Edge>,
    pub kinds: Vec<EdgeKind>,
    /// Legend entries for node outlines: text and colour.
    pub outlines: Vec<(String, RGBColor)>,
}

/// A node's box in pixels (top-left corner, width, height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Placed {
    /// Whether the two boxes share any interior point.
    pub fn overlaps(&self, o: &Placed) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
    fn centre_y(&self) -> f64 {
        self.y + self.h / 2.0
    }
}

/// Where everything goes: one box per node (same indices as
/// [`LayeredGraph::nodes`]), each column's left edge, the order of the
/// nodes in each column (top to bottom), and the canvas size.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub boxes: Vec<Placed>,
    pub column_x: Vec<f64>,
    pub order: Vec<Vec<usize>>,
    pub size: (u32, u32),
    /// Edge crossings between neighbouring columns after the sweeps.
    pub crossings: usize,
}

impl LayeredGraph {
    /// The number of columns (one past the largest layer).
    pub fn columns(&self) -> usize {
        self.nodes.iter().map(|n| n.layer + 1).max().unwrap_or(0)
    }

    /// Orders each column by barycentre sweeps and places every node.
    pub fn layout(&self) -> Layout {
        let order = order_columns(self);
        let crossings = count_crossings(self, &order);
        let widths: Vec<f64> = (0..self.columns())
            .map(|c| {
                order[c]
                    .iter()
                    .map(|&i| raster::text_width(&self.nodes[i].label, f64::from(NODE_FONT_PX)))
                    .chain(self.headers.get(c).map(|h| header_width(h)))
                    .fold(60.0_f64, f64::max)
                    + 2.0 * PAD_X
            })
            .collect();
        let tallest = order.iter().map(Vec::len).max().unwrap_or(0) as f64;
        let body = tallest.max(1.0) * ROW_PITCH;
        let top = MARGIN + self.title_height() + HEADER_HEIGHT;
        let mut boxes = vec![
            Placed {
                x: 0.0,
                y: 0.0,
                w: 0.0,
                h: 0.0
            };
            self.nodes.len()
        ];
        let mut column_x = Vec::new();
        let mut x = MARGIN;
        for (c, col) in order.iter().enumerate() {
            column_x.push(x);
            let y0 = top + (body - col.len() as f64 * ROW_PITCH) / 2.0;
            for (r, &i) in col.iter().enumerate() {
                let cy = y0 + (r as f64 + 0.5) * ROW_PITCH;
                boxes[i] = Placed {
                    x,
                    y: cy - NODE_HEIGHT / 2.0,
                    w: widths[c],
                    h: NODE_HEIGHT,
                };
            }
            x += widths[c] + COLUMN_GAP;
        }
        let width = (x - COLUMN_GAP + MARGIN).max(self.legend_width() + 2.0 * MARGIN);
        let height = top + body + self.legend_rows(width) as f64 * LEGEND_ROW + MARGIN + 10.0;
        Layout {
            boxes,
            column_x,
            order,
            size: (width.ceil() as u32, height.ceil() as u32),
            crossings,
        }
    }

    fn title_height(&self) -> f64 {
        if self.title.is_empty() {
            0.0
        } else {
            40.0
        }
    }

    /// The legend's entries: the kinds some edge has, then the outlines;
    /// each with its width (px).
    fn legend_entries(&self) -> Vec<(LegendKey, String, f64)> {
        let font = f64::from(GRAPH_LEGEND_FONT_PX);
        let used = |k: usize| self.edges.iter().any(|e| e.kind == k);
        let kinds = self.kinds.iter().enumerate().filter(|(k, _)| used(*k));
        kinds
            .map(|(k, kind)| {
                let w = 56.0 + raster::text_width(&kind.label, font);
                (LegendKey::Kind(k), kind.label.clone(), w)
            })
            .chain(self.outlines.iter().enumerate().map(|(i, (l, _))| {
                (
                    LegendKey::Outline(i),
                    l.clone(),
                    40.0 + raster::text_width(l, font),
                )
            }))
            .collect()
    }

    fn legend_width(&self) -> f64 {
        self.legend_entries()
            .iter()
            .map(|(_, _, w)| w + 28.0)
            .fold(0.0, f64::max)
    }

    /// Legend entries packed into rows that fit `width`.
    fn legend_layout(&self, width: f64) -> Vec<Vec<(usize, f64)>> {
        let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
        let mut x = MARGIN;
        for (i, (_, _, w)) in self.legend_entries().iter().enumerate() {
            if rows.is_empty() || x + w > width - MARGIN {
                rows.push(Vec::new());
                x = MARGIN;
            }
            if let Some(row) = rows.last_mut() {
                row.push((i, x));
            }
            x += w + 28.0;
        }
        rows
    }

    fn legend_rows(&self, width: f64) -> usize {
        self.legend_layout(width).len()
    }

    /// The drawing as SVG text (text stays text, `font-family="sans-serif"`).
    pub fn to_svg(&self) -> Result<String, String> {
        let layout = self.layout();
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, layout.size).into_drawing_area();
            self.draw(&root, &layout)?;
        }
        Ok(svg)
    }

    /// The drawing as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        use image::ImageEncoder;
        let layout = self.layout();
        let (w, h) = layout.size;
        const MAX_SIDE: u32 = 1 << 14;
        if w > MAX_SIDE || h > MAX_SIDE {
            return Err(format!(
                "canvas {w}x{h} px is larger than {MAX_SIDE} px a side"
            ));
        }
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = raster::PngBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            self.draw(&root, &layout)?;
        }
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(&rgb, w, h, image::ColorType::Rgb8)
            .map_err(|e| format!("PNG encoding failed: {e}"))?;
        Ok(png)
    }

    /// Writes the drawing to `path` atomically, as SVG or PNG by its
    /// extension; any other extension is refused naming it.
    pub fn render(&self, path: &Path) -> Result<(), ReportError> {
        let err = |message: String| ReportError::Plot {
            path: path.to_path_buf(),
            message,
        };
        let bytes = match GraphFormat::of(path).map_err(err)? {
            GraphFormat::Svg => self.to_svg().map_err(err)?.into_bytes(),
            GraphFormat::Png => self.to_png().map_err(err)?,
        };
        write_atomic(path, &bytes)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        layout: &Layout,
    ) -> Result<(), String> {
        ensure_font()?;
        let fail = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(fail)?;
        if !self.title.is_empty() {
            let style = text_style(24, HPos::Center, &BLACK);
            let x = layout.size.0 as i32 / 2;
            root.draw_text(&self.title, &style, (x, (MARGIN + 14.0) as i32))
                .map_err(fail)?;
        }
        draw_headers(self, root, layout).map_err(fail)?;
        // Thin edges first, so the thick (the modulatory) stay on top.
        let mut edges: Vec<&Edge> = self.edges.iter().collect();
        edges.sort_by_key(|e| self.kinds.get(e.kind).map_or(0, |k| k.width));
        for e in edges {
            draw_edge(self, root, layout, e).map_err(fail)?;
        }
        for (n, b) in self.nodes.iter().zip(&layout.boxes) {
            draw_node(root, n, b).map_err(fail)?;
        }
        draw_legend(self, root, layout).map_err(fail)?;
        root.present().map_err(fail)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LegendKey {
    Kind(usize),
    Outline(usize),
}

/// The image formats [`LayeredGraph::render`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraphFormat {
    Svg,
    Png,
}

impl GraphFormat {
    /// The format of `path` by its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<GraphFormat, String> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("svg") => Ok(GraphFormat::Svg),
            Some("png") => Ok(GraphFormat::Png),
            Some(other) => Err(format!(
                "cannot write .{other} files: give a file name ending in .svg or .png"
            )),
            None => Err("the file name has no extension: give .svg or .png".into()),
        }
    }
}

fn header_width(h: &str) -> f64 {
    h.split('\n')
        .map(|l| raster::text_width(l, f64::from(HEADER_FONT_PX)))
        .fold(0.0, f64::max)
}

fn text_style(size: u32, h: HPos, color: &'static RGBColor) -> TextStyle<'static> {
    TextStyle::from((FONT_FAMILY, size).into_font())
        .color(color)
        .pos(Pos::new(h, VPos::Center))
}

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_headers<DB: DrawingBackend>(
    g: &LayeredGraph,
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
) -> Drawn<DB> {
    let style = text_style(HEADER_FONT_PX, HPos::Center, &HEADER_GREY);
    let top = MARGIN + g.title_height();
    for (c, header) in g.headers.iter().enumerate() {
        let Some(col) = layout.order.get(c) else {
            break;
        };
        let Some(&first) = col.first() else {
            continue;
        };
        let b = layout.boxes[first];
        let x = (b.x + b.w / 2.0) as i32;
        let lines: Vec<&str> = header.split('\n').collect();
        for (i, line) in lines.iter().enumerate() {
            let y =
                top + HEADER_HEIGHT / 2.0 + (i as f64 - (lines.len() as f64 - 1.0) / 2.0) * 24.0;
            root.draw_text(line, &style, (x, y as i32))?;
        }
    }
    Ok(())
}

fn draw_node<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, n: &Node, b: &Placed) -> Drawn<DB> {
    let (x0, y0) = (b.x as i32, b.y as i32);
    let (x1, y1) = ((b.x + b.w) as i32, (b.y + b.h) as i32);
    let fill = if n.source {
        RGBColor(0xEE, 0xEE, 0xEE)
    } else {
        RGBColor(0xFF, 0xFF, 0xFF)
    };
    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], fill.filled()))?;
    let (color, width) = match n.outline {
        Some(c) => (c, 3),
        None => (RGBColor(0x44, 0x44, 0x44), 1),
    };
    root.draw(&Rectangle::new(
        [(x0, y0), (x1, y1)],
        color.stroke_width(width),
    ))?;
    let style = text_style(NODE_FONT_PX, HPos::Center, &BLACK);
    root.draw_text(&n.label, &style, ((x0 + x1) / 2, (y0 + y1) / 2))
}

/// The curve of an edge as a polyline: a cubic from the right side of the
/// source to the left side of the target; an edge back to an earlier
/// column runs from the source's left side to the target's right side; an
/// edge within a column leaves and enters on the right, bending out into
/// the gap.
fn edge_path(a: &Placed, b: &Placed) -> (Vec<(f64, f64)>, (f64, f64)) {
    let (p0, p3, c1, c2) = if b.x > a.x + a.w {
        let p0 = (a.x + a.w, a.centre_y());
        let p3 = (b.x - 2.0, b.centre_y());
        let dx = (p3.0 - p0.0) * 0.5;
        (p0, p3, (p0.0 + dx, p0.1), (p3.0 - dx, p3.1))
    } else if a.x > b.x + b.w {
        let p0 = (a.x, a.centre_y());
        let p3 = (b.x + b.w + 2.0, b.centre_y());
        let dx = (p0.0 - p3.0) * 0.5;
        (p0, p3, (p0.0 - dx, p0.1), (p3.0 + dx, p3.1))
    } else {
        let p0 = (a.x + a.w, a.centre_y());
        let p3 = (b.x + b.w + 2.0, b.centre_y());
        let out = p0.0.max(p3.0) + COLUMN_GAP * 0.6;
        (p0, p3, (out, p0.1), (out, p3.1))
    };
    let pts: Vec<(f64, f64)> = (0..=32)
        .map(|i| {
            let t = f64::from(i) / 32.0;
            let u = 1.0 - t;
            let f = |a: f64, b: f64, c: f64, d: f64| {
                u * u * u * a + 3.0 * u * u * t * b + 3.0 * u * t * t * c + t * t * t * d
            };
            (f(p0.0, c1.0, c2.0, p3.0), f(p0.1, c1.1, c2.1, p3.1))
        })
        .collect();
    // The direction at the end, for the arrowhead.
    let dir = (p3.0 - c2.0, p3.1 - c2.1);
    (pts, dir)
}

fn draw_edge<DB: DrawingBackend>(
    g: &LayeredGraph,
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    e: &Edge,
) -> Drawn<DB> {
    let Some(kind) = g.kinds.get(e.kind) else {
        return Ok(());
    };
    let (pts, dir) = edge_path(&layout.boxes[e.from], &layout.boxes[e.to]);
    draw_stroke(root, &pts, kind)?;
    let end = pts[pts.len() - 1];
    draw_head(root, end, dir, kind)
}

fn draw_stroke<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    pts: &[(f64, f64)],
    kind: &EdgeKind,
) -> Drawn<DB> {
    let style = kind.color.stroke_width(kind.width);
    let px = |p: &(f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    if !kind.dashed {
        return root.draw(&PathElement::new(
            pts.iter().map(px).collect::<Vec<_>>(),
            style,
        ));
    }
    // Dashes of 9 px with 6 px gaps along the polyline.
    let (on, off) = (9.0, 6.0);
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut phase = 0.0;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len / 1.5).ceil().max(1.0) as usize;
        for s in 0..steps {
            let t = s as f64 / steps as f64;
            let p = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if phase < on {
                run.push(p);
            } else if run.len() > 1 {
                root.draw(&PathElement::new(
                    run.iter().map(px).collect::<Vec<_>>(),
                    style,
                ))?;
                run.clear();
            } else {
                run.clear();
            }
            phase = (phase + len / steps as f64) % (on + off);
        }
    }
    if let Some(last) = pts.last() {
        run.push(*last);
    }
    if run.len() > 1 {
        root.draw(&PathElement::new(
            run.iter().map(px).collect::<Vec<_>>(),
            style,
        ))?;
    }
    Ok(())
}

fn draw_head<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    end: (f64, f64),
    dir: (f64, f64),
    kind: &EdgeKind,
) -> Drawn<DB> {
    let len = (dir.0 * dir.0 + dir.1 * dir.1).sqrt().max(1e-9);
    let (ux, uy) = (dir.0 / len, dir.1 / len);
    let (nx, ny) = (-uy, ux);
    let px = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    let color = kind.color;
    match kind.head {
        Arrowhead::Triangle => {
            let (s, w) = (13.0, 6.0);
            let base = (end.0 - ux * s, end.1 - uy * s);
            root.draw(&Polygon::new(
                vec![
                    px(end.0, end.1),
                    px(base.0 + nx * w, base.1 + ny * w),
                    px(base.0 - nx * w, base.1 - ny * w),
                ],
                color.filled(),
            ))
        }
        Arrowhead::Bar => {
            let w = 8.0;
            root.draw(&PathElement::new(
                vec![
                    px(end.0 + nx * w, end.1 + ny * w),
                    px(end.0 - nx * w, end.1 - ny * w),
                ],
                color.stroke_width(3),
            ))
        }
        Arrowhead::Dot => root.draw(&Circle::new(
            px(end.0 - ux * 5.0, end.1 - uy * 5.0),
            6,
            color.filled(),
        )),
    }
}

fn draw_legend<DB: DrawingBackend>(
    g: &LayeredGraph,
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
) -> Drawn<DB> {
    let width = f64::from(layout.size.0);
    let rows = g.legend_layout(width);
    let y_top = f64::from(layout.size.1) - MARGIN - rows.len() as f64 * LEGEND_ROW;
    let style = text_style(GRAPH_LEGEND_FONT_PX, HPos::Left, &BLACK);
    let entries = g.legend_entries();
    for (r, row) in rows.iter().enumerate() {
        let y = y_top + (r as f64 + 0.5) * LEGEND_ROW;
        for &(i, x) in row {
            let (key, label, _) = &entries[i];
            let text_x = if let LegendKey::Kind(k) = *key {
                let kind = &g.kinds[k];
                let pts = [(x, y), (x + 44.0, y)];
                draw_stroke(root, &pts, kind)?;
                draw_head(root, (x + 46.0, y), (1.0, 0.0), kind)?;
                x + 56.0
            } else {
                let LegendKey::Outline(o) = *key else {
                    continue;
                };
                let (_, color) = g.outlines[o];
                root.draw(&Rectangle::new(
                    [
                        (x as i32, (y - 10.0) as i32),
                        ((x + 30.0) as i32, (y + 10.0) as i32),
                    ],
                    color.stroke_width(3),
                ))?;
                x + 40.0
            };
            root.draw_text(label, &style, (text_x as i32, y as i32))?;
        }
    }
    Ok(())
}

/// Each column's nodes, top to bottom: first in node order, then improved
/// by barycentre sweeps (left to right on the predecessors' positions,
/// right to left on the successors'), keeping the order with the fewest
/// crossings.
pub fn order_columns(g: &LayeredGraph) -> Vec<Vec<usize>> {
    let mut order: Vec<Vec<usize>> = vec![Vec::new(); g.columns()];
    for (i, n) in g.nodes.iter().enumerate() {
        order[n.layer].push(i);
    }
    let mut best = order.clone();
    let mut best_crossings = count_crossings(g, &order);
    for sweep in 0..8 {
        let forward = sweep % 2 == 0;
        let columns: Vec<usize> = if forward {
            (1..order.len()).collect()
        } else {
            (0..order.len().saturating_sub(1)).rev().collect()
        };
        for c in columns {
            let rank = ranks(g, &order);
            let key = |i: usize| barycentre(g, &rank, i, forward);
            let mut keyed: Vec<(f64, usize)> = order[c].iter().map(|&i| (key(i), i)).collect();
            // Nodes without neighbours on that side keep their position.
            for (p, k) in keyed.iter_mut().enumerate() {
                if k.0.is_nan() {
                    k.0 = p as f64 / order[c].len().max(1) as f64;
                }
            }
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
            order[c] = keyed.into_iter().map(|(_, i)| i).collect();
        }
        let n = count_crossings(g, &order);
        if n < best_crossings {
            best_crossings = n;
            best = order.clone();
        }
    }
    best
}

/// Each node's position in its column, scaled to [0, 1).
fn ranks(g: &LayeredGraph, order: &[Vec<usize>]) -> Vec<f64> {
    let mut rank = vec![0.0; g.nodes.len()];
    for col in order {
        for (p, &i) in col.iter().enumerate() {
            rank[i] = (p as f64 + 0.5) / col.len() as f64;
        }
    }
    rank
}

/// The mean rank of `i`'s neighbours in earlier columns (`forward`) or in
/// later ones; NaN without any.
fn barycentre(g: &LayeredGraph, rank: &[f64], i: usize, forward: bool) -> f64 {
    let layer = g.nodes[i].layer;
    let (sum, n) = g
        .edges
        .iter()
        .filter_map(|e| {
            let other = if e.to == i {
                e.from
            } else if e.from == i {
                e.to
            } else {
                return None;
            };
            let l = g.nodes[other].layer;
            let side = if forward { l < layer } else { l > layer };
            side.then_some(rank[other])
        })
        .fold((0.0, 0usize), |(s, n), r| (s + r, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Crossings among the edges between the same pair of columns, over all
/// pairs of columns (the edges' end ranks interleave).
pub fn count_crossings(g: &LayeredGraph, order: &[Vec<usize>]) -> usize {
    let rank = ranks(g, order);
    let spans: Vec<(usize, usize, f64, f64)> = g
        .edges
        .iter()
        .filter(|e| g.nodes[e.from].layer != g.nodes[e.to].layer)
        .map(|e| {
            let (a, b) = (&g.nodes[e.from], &g.nodes[e.to]);
            (a.layer, b.layer, rank[e.from], rank[e.to])
        })
        .collect();
    let mut n = 0;
    for (i, a) in spans.iter().enumerate() {
        for b in &spans[i + 1..] {
            if a.0 == b.0 && a.1 == b.1 && (a.2 - b.2) * (a.3 - b.3) < 0.0 {
                n += 1;
            }
        }
    }
    n
}
