//! Overview plot in the layout of the paper's Figs. 10–13: table and bit speed, surface
//! torque, WOB and TOB against time. Text is drawn with the DejaVu Sans font shipped in
//! `assets/`, so no system font library is needed.

use drillsim::sim::{column, NCOL};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

static FONT: Once = Once::new();
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

fn register_font() {
    FONT.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES)
            .ok()
            .expect("bundled font is valid");
    });
}

/// The legend box, the same in every figure.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    position: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| anyhow::anyhow!("plot: {e:?}"))
}

/// A white figure with its title; the rest of the area for the panels.
fn canvas<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
) -> anyhow::Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    register_font();
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    root.titled(title, ("sans-serif", 22)).map_err(err)
}

/// Axes, grid and their labels, the same in every figure.
fn draw_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    x: &str,
    y: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| anyhow::anyhow!("plot: {e:?}"))
}

/// One panel: a y-axis label and its curves (column, legend, scale, colour), and the
/// curves drawn only where their column varies (the set points of an operation).
struct Panel {
    ylabel: &'static str,
    curves: Vec<(&'static str, &'static str, f64, RGBColor)>,
    optional: Vec<(&'static str, &'static str, f64, RGBColor)>,
}

/// A vertical line at a schedule change, a layer change or a drive switch.
#[derive(Clone, Debug)]
pub struct Mark {
    pub time_s: f64,
    pub label: String,
}

fn panels(observer: bool) -> Vec<Panel> {
    let mut v = vec![
        Panel {
            ylabel: "speed (rad/s)",
            curves: vec![
                (
                    "table_speed_rad_s",
                    "rotary table",
                    1.0,
                    RGBColor(31, 119, 180),
                ),
                ("bit_speed_rad_s", "bit", 1.0, RGBColor(214, 39, 40)),
            ],
            optional: vec![(
                "rotary_speed_set_rad_s",
                "set point",
                1.0,
                RGBColor(90, 90, 90),
            )],
        },
        Panel {
            ylabel: "surface torque (kN m)",
            curves: vec![(
                "surface_torque_n_m",
                "surface torque",
                1e-3,
                RGBColor(44, 160, 44),
            )],
            optional: vec![],
        },
        Panel {
            ylabel: "WOB (kN)",
            curves: vec![("wob_n", "weight on bit", 1e-3, RGBColor(148, 103, 189))],
            optional: vec![(
                "indicated_wob_n",
                "indicated (hook load)",
                1e-3,
                RGBColor(90, 90, 90),
            )],
        },
        Panel {
            ylabel: "TOB (kN m)",
            curves: vec![("tob_n_m", "torque on bit", 1e-3, RGBColor(255, 127, 14))],
            optional: vec![],
        },
    ];
    if observer {
        v.push(Panel {
            ylabel: "bit speed (rad/s): estimated vs true",
            curves: vec![
                ("bit_speed_rad_s", "true", 1.0, RGBColor(214, 39, 40)),
                (
                    "bit_speed_est_rad_s",
                    "observer",
                    1.0,
                    RGBColor(31, 119, 180),
                ),
            ],
            optional: vec![],
        });
    }
    v
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    rows: &[[f64; NCOL]],
    title: &str,
    marks: &[Mark],
    observer: bool,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let panels = panels(observer);
    let areas = root.split_evenly((panels.len(), 1));
    let t0 = rows.first().map_or(0.0, |r| r[0]);
    let t1 = rows.last().map_or(1.0, |r| r[0]).max(t0 + 1e-9);
    let varies = |col: &str| {
        let c = column(col);
        rows.iter().any(|r| r[c] != rows[0][c])
    };
    for (k, (area, mut panel)) in areas.iter().zip(panels).enumerate() {
        let optional: Vec<_> = panel
            .optional
            .iter()
            .copied()
            .filter(|&(col, ..)| varies(col))
            .collect();
        panel.curves.extend(optional);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &(col, _, scale, _) in &panel.curves {
            let c = column(col);
            for r in rows {
                lo = lo.min(r[c] * scale);
                hi = hi.max(r[c] * scale);
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            lo = 0.0;
            hi = 1.0;
        }
        let pad = 0.05 * (hi - lo).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(err)?;
        draw_mesh(&mut chart, "time (s)", panel.ylabel)?;
        for (i, m) in marks.iter().enumerate() {
            let (y0, y1) = (lo - pad, hi + pad);
            chart
                .draw_series(DashedLineSeries::new(
                    [(m.time_s, y0), (m.time_s, y1)],
                    6,
                    4,
                    RGBColor(120, 120, 120).stroke_width(1),
                ))
                .map_err(err)?;
            if k == 0 {
                // Labels staggered so marks close in time stay readable.
                let y = y1 - (0.08 + 0.09 * (i % 3) as f64) * (y1 - y0);
                chart
                    .draw_series([Text::new(
                        format!(" {}", m.label),
                        (m.time_s, y),
                        ("sans-serif", 12).into_font().color(&RGBColor(60, 60, 60)),
                    )])
                    .map_err(err)?;
            }
        }
        for &(col, name, scale, color) in &panel.curves {
            let c = column(col);
            chart
                .draw_series(LineSeries::new(
                    rows.iter().map(|r| (r[0], r[c] * scale)),
                    color.stroke_width(1),
                ))
                .map_err(err)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

pub const SIZE: (u32, u32) = (1200, 1400);

/// Renders one drawing to SVG text and PNG bytes; `$draw` is run once per backend.
macro_rules! svg_and_png {
    ($size:expr, |$root:ident| $draw:expr) => {{
        let size: (u32, u32) = $size;
        let mut svg = String::new();
        {
            let $root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            $draw?;
        }
        let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
        {
            let $root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            $draw?;
        }
        Ok((svg, image_png(&buf, size)?))
    }};
}

/// The overview figure as (SVG text, PNG bytes).
pub fn overview_files(
    rows: &[[f64; NCOL]],
    title: &str,
    marks: &[Mark],
    observer: bool,
) -> anyhow::Result<(String, Vec<u8>)> {
    let size = if observer {
        (SIZE.0, SIZE.1 * 5 / 4)
    } else {
        SIZE
    };
    svg_and_png!(size, |root| draw(root, rows, title, marks, observer))
}

/// Encodes an RGB buffer as PNG with the `image` crate that plotters already builds.
fn image_png(rgb: &[u8], size: (u32, u32)) -> anyhow::Result<Vec<u8>> {
    let img = image::RgbImage::from_raw(size.0, size.1, rgb.to_vec())
        .ok_or_else(|| anyhow::anyhow!("plot buffer size"))?;
    let mut out = std::io::Cursor::new(vec![]);
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

/// Mode shapes: one panel per mode, shape against depth below the kelly top.
pub fn mode_shapes<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    depth: &[f64],
    omega: &[f64],
    shapes: &[Vec<f64>],
    ylabel: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let count = shapes.len().min(8);
    let areas = root.split_evenly((2, 4));
    let dmax = depth.last().copied().unwrap_or(1.0).max(1e-9);
    for (k, area) in areas.iter().enumerate().take(count) {
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(28)
            .caption(
                format!(
                    "mode {}: {:.3} rad/s ({:.4} Hz)",
                    k + 1,
                    omega[k],
                    omega[k] / std::f64::consts::TAU
                ),
                ("sans-serif", 14),
            )
            .x_label_area_size(32)
            .y_label_area_size(56)
            .build_cartesian_2d(-1.1f64..1.1f64, dmax..0.0f64)
            .map_err(err)?;
        draw_mesh(&mut chart, ylabel, "depth below kelly top (m)")?;
        let color = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(
                shapes[k].iter().zip(depth).map(|(v, d)| (*v, *d)),
                color.stroke_width(2),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                shapes[k]
                    .iter()
                    .zip(depth)
                    .map(|(v, d)| Circle::new((*v, *d), 2, color.filled())),
            )
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Mode-shape figure as (SVG text, PNG bytes).
pub fn mode_shapes_files(
    title: &str,
    depth: &[f64],
    omega: &[f64],
    shapes: &[Vec<f64>],
    xlabel: &str,
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1600, 1000), |root| mode_shapes(
        root, title, depth, omega, shapes, xlabel
    ))
}

/// LQR gains against depth (the paper's Fig. 7): one panel per gain.
pub fn gains_vs_depth<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    depth: &[f64],
    gains: &[[f64; 5]],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let areas = root.split_evenly((5, 1));
    let (d0, d1) = (
        depth.first().copied().unwrap_or(0.0),
        depth.last().copied().unwrap_or(1.0),
    );
    let (d0, d1) = if d1 > d0 {
        (d0, d1)
    } else {
        (d0 - 1.0, d0 + 1.0)
    };
    let units = [
        "K1 (V/A)",
        "K2 (V/rad)",
        "K3 (V s/rad)",
        "K4 (V/rad)",
        "K5 (V s/rad)",
    ];
    for (k, area) in areas.iter().enumerate() {
        let lo = gains.iter().map(|g| g[k]).fold(f64::INFINITY, f64::min);
        let hi = gains.iter().map(|g| g[k]).fold(f64::NEG_INFINITY, f64::max);
        let pad = 0.1 * (hi - lo).max(1e-3 * hi.abs().max(1e-12));
        let mut chart = ChartBuilder::on(area)
            .margin(6)
            .margin_right(28)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(d0..d1, (lo - pad)..(hi + pad))
            .map_err(err)?;
        draw_mesh(&mut chart, "depth (m)", units[k])?;
        let color = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(
                depth.iter().zip(gains).map(|(d, g)| (*d, g[k])),
                color.stroke_width(2),
            ))
            .map_err(err)?;
        chart
            .draw_series(
                depth
                    .iter()
                    .zip(gains)
                    .map(|(d, g)| Circle::new((*d, g[k]), 3, color.filled())),
            )
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The gains-against-depth figure as (SVG text, PNG bytes).
pub fn gains_files(
    title: &str,
    depth: &[f64],
    gains: &[[f64; 5]],
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1000, 1400), |root| gains_vs_depth(
        root, title, depth, gains
    ))
}

/// Bit speed of several runs, one panel each (for `drillsim compare`).
pub fn compare_bit_speed<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    runs: &[(String, Vec<[f64; NCOL]>)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, "bit speed (red) and rotary table speed (blue)")?;
    let areas = root.split_evenly((runs.len().max(1), 1));
    let (cb, ct) = (column("bit_speed_rad_s"), column("table_speed_rad_s"));
    let lo = runs
        .iter()
        .flat_map(|r| r.1.iter().map(|x| x[cb].min(x[ct])))
        .fold(f64::INFINITY, f64::min)
        .min(0.0);
    let hi = runs
        .iter()
        .flat_map(|r| r.1.iter().map(|x| x[cb].max(x[ct])))
        .fold(f64::NEG_INFINITY, f64::max)
        .max(1.0);
    for (area, (name, rows)) in areas.iter().zip(runs) {
        let t1 = rows.last().map_or(1.0, |r| r[0]).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(28)
            .caption(name, ("sans-serif", 15))
            .x_label_area_size(30)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..t1, lo..hi)
            .map_err(err)?;
        draw_mesh(&mut chart, "time (s)", "speed (rad/s)")?;
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r[0], r[ct])),
                RGBColor(31, 119, 180).stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r[0], r[cb])),
                RGBColor(214, 39, 40).stroke_width(1),
            ))
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The comparison figure as (SVG text, PNG bytes).
pub fn compare_files(runs: &[(String, Vec<[f64; NCOL]>)]) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1200, 300 * runs.len().max(1) as u32 + 60), |root| {
        compare_bit_speed(root, runs)
    })
}

/// Threshold rotary speed against WOB, one line per drive (the paper's Figs. 15–16).
pub fn threshold_map<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let pts = || series.iter().flat_map(|s| s.1.iter().copied());
    let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let y1 = pts().map(|p| p.1).fold(1.0, f64::max);
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x0 * 1e-3..x1 * 1e-3, 0.0..y1 * 1.1)
        .map_err(err)?;
    draw_mesh(
        &mut chart,
        "applied WOB (kN)",
        "threshold rotary speed (rad/s)",
    )?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
    ];
    for (k, (name, p)) in series.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|(w, t)| (w * 1e-3, *t)),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(
                p.iter()
                    .map(|(w, t)| Circle::new((w * 1e-3, *t), 3, c.filled())),
            )
            .map_err(err)?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The threshold map as (SVG text, PNG bytes).
pub fn threshold_files(
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1000, 700), |root| threshold_map(root, title, series))
}

/// The observer suite (`drillsim observe`): per case, the bit-speed estimate's RMS error
/// over ω_d against the stick detection's F1, one colour per drive.
pub fn observe_scatter<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let x1 = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.0))
        .fold(0.2, f64::max)
        * 1.05;
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..x1, 0.0..1.05)
        .map_err(err)?;
    draw_mesh(
        &mut chart,
        "bit-speed estimate: RMS error / rotary speed",
        "stick detection F1",
    )?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
    ];
    for (k, (name, p)) in series.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(p.iter().map(|&(x, y)| Circle::new((x, y), 4, c.filled())))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, c.filled()));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The observer suite's picture as (SVG text, PNG bytes).
pub fn observe_files(
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1000, 700), |root| observe_scatter(root, title, series))
}

/// A map of a value over two axes (a sweep's grid): one coloured cell per grid point,
/// white (0) to red (`v_max` and above), grey where the case failed; cells flagged in
/// `marked` get a black dot and those in `crossed` a black cross; an optional curve is
/// drawn over it (the linear threshold).
pub struct HeatMap<'a> {
    /// Picture title (says which branch and criterion it shows).
    pub title: &'a str,
    /// Axis labels with units.
    pub x_label: &'a str,
    /// Axis labels with units.
    pub y_label: &'a str,
    /// Grid values along x and y (each sorted ascending).
    pub xs: &'a [f64],
    /// Grid values along y.
    pub ys: &'a [f64],
    /// value[iy][ix]; None = failed case.
    pub value: &'a [Vec<Option<f64>>],
    /// The colour scale's top.
    pub v_max: f64,
    /// What the colour means.
    pub value_label: &'a str,
    /// Cells with a dot, and what a dot means.
    pub marked: (&'a [Vec<bool>], &'a str),
    /// Cells with a cross, and what a cross means.
    pub crossed: (&'a [Vec<bool>], &'a str),
    /// A curve over the map, and its name.
    pub curve: Option<(&'a [(f64, f64)], &'a str)>,
}

fn heat_color(f: f64) -> RGBColor {
    let f = f.clamp(0.0, 1.0);
    // White → yellow → red.
    if f < 0.5 {
        let g = 2.0 * f;
        RGBColor(255, 255, (255.0 * (1.0 - g)) as u8)
    } else {
        let g = 2.0 * (f - 0.5);
        RGBColor(255, (255.0 * (1.0 - g)) as u8, 0)
    }
}

fn cell_edges(v: &[f64]) -> Vec<f64> {
    if v.len() == 1 {
        let h = 0.5 * v[0].abs().max(1.0) * 0.1;
        return vec![v[0] - h, v[0] + h];
    }
    let mut e = vec![v[0] - 0.5 * (v[1] - v[0])];
    for w in v.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(v[v.len() - 1] + 0.5 * (v[v.len() - 1] - v[v.len() - 2]));
    e
}

/// Draws a [`HeatMap`].
pub fn heat_map<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &HeatMap) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, m.title)?;
    let (xe, ye) = (cell_edges(m.xs), cell_edges(m.ys));
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .margin_right(28)
        .x_label_area_size(44)
        .y_label_area_size(72)
        .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
        .map_err(err)?;
    draw_mesh(&mut chart, m.x_label, m.y_label)?;
    for (iy, row) in m.value.iter().enumerate() {
        for (ix, v) in row.iter().enumerate() {
            let color = match v {
                Some(v) if v.is_finite() => heat_color(v / m.v_max),
                _ => RGBColor(160, 160, 160),
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(xe[ix], ye[iy]), (xe[ix + 1], ye[iy + 1])],
                    color.filled(),
                )))
                .map_err(err)?;
        }
    }
    let centres = |flags: &[Vec<bool>]| -> Vec<(f64, f64)> {
        let mut p = vec![];
        for (iy, row) in flags.iter().enumerate() {
            for (ix, f) in row.iter().enumerate() {
                if *f {
                    p.push((m.xs[ix], m.ys[iy]));
                }
            }
        }
        p
    };
    chart
        .draw_series(
            centres(m.marked.0)
                .into_iter()
                .map(|p| Circle::new(p, 4, BLACK.filled())),
        )
        .map_err(err)?
        .label(m.marked.1)
        .legend(|(x, y)| Circle::new((x + 9, y), 4, BLACK.filled()));
    chart
        .draw_series(
            centres(m.crossed.0)
                .into_iter()
                .map(|p| Cross::new(p, 6, BLACK.stroke_width(2))),
        )
        .map_err(err)?
        .label(m.crossed.1)
        .legend(|(x, y)| Cross::new((x + 9, y), 6, BLACK.stroke_width(2)));
    if let Some((curve, name)) = m.curve {
        let c = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(curve.iter().copied(), c.stroke_width(3)))
            .map_err(err)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3)));
    }
    // The colour scale, in words: the legend's last entries.
    for (f, text) in [(0.0, "0"), (0.5, "half"), (1.0, "top")] {
        let c = heat_color(f);
        let label = format!("{} {text} ({:.3})", m.value_label, f * m.v_max);
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], c.filled()));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A [`HeatMap`] as (SVG text, PNG bytes).
pub fn heat_map_files(m: &HeatMap) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1000, 760), |root| heat_map(root, m))
}

/// Lines of values against one axis (the paper's Fig. 14: bit speed min/mean/max against
/// rotary speed).
pub fn lines_against<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let pts = || series.iter().flat_map(|s| s.1.iter().copied());
    let (x0, x1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (y0, y1) = pts().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let (y0, y1) = if y0.is_finite() && y1 > y0 {
        (y0, y1)
    } else {
        (0.0, 1.0)
    };
    let pad = 0.05 * (y1 - y0);
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .margin_right(28)
        .x_label_area_size(44)
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(err)?;
    draw_mesh(&mut chart, x_label, y_label)?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ];
    for (k, (name, p)) in series.iter().enumerate() {
        let c = colors[k % colors.len()];
        chart
            .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(p.iter().map(|q| Circle::new(*q, 3, c.filled())))
            .map_err(err)?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(err)?;
    Ok(())
}

/// [`lines_against`] as (SVG text, PNG bytes).
pub fn lines_files(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1000, 700), |root| lines_against(
        root, title, x_label, y_label, series
    ))
}
