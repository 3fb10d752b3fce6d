//! Overview plot in the layout of the paper's Figs. 10–13: table and bit speed, surface
//! torque, WOB and TOB against time. Text is drawn with the DejaVu Sans font shipped in
//! `assets/`, so no system font library is needed.

use drillsim::sim::{column, Column, NCOL};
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
    let xr = chart.plotting_area().get_x_range();
    let yr = chart.plotting_area().get_y_range();
    let (xd, yd) = (
        tick_decimals(xr.end - xr.start),
        tick_decimals(yr.end - yr.start),
    );
    let x_fmt = move |v: &f64| tick_label(*v, xd);
    let y_fmt = move |v: &f64| tick_label(*v, yd);
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| anyhow::anyhow!("plot: {e:?}"))
}

/// Decimals that tell ticks apart on an axis spanning `span`: plotters puts at most ten ticks
/// on an axis, at steps of 1, 2 or 5 (or 2.5) times a power of ten, so one digit below the
/// tenth of the span is enough.
fn tick_decimals(span: f64) -> usize {
    let step = (span.abs() / 10.0).max(1e-12);
    (1.0 - step.log10().floor()).clamp(0.0, 12.0) as usize
}

/// A tick label with at most `decimals` digits, trailing zeros dropped; never "-0" (a tick
/// at zero that rounding left negative).
fn tick_label(v: f64, decimals: usize) -> String {
    let mut text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.truncate(text.trim_end_matches('0').trim_end_matches('.').len());
    }
    match text.strip_prefix('-') {
        Some(rest) if rest == "0" => rest.to_string(),
        _ => text,
    }
}

/// What the overview figure draws: the time series, the marked events, the metrics window
/// and the shaded intervals.
pub struct Overview<'a> {
    /// Output rows (`sim::COLUMNS`).
    pub rows: &'a [[f64; NCOL]],
    /// Figure title.
    pub title: &'a str,
    /// Dashed lines at schedule changes, layer changes, drive switches and stalls.
    pub marks: &'a [Mark],
    /// Whether the observer's columns are drawn (a fifth panel).
    pub observer: bool,
    /// The metrics window (start, end), s.
    pub window: (f64, f64),
    /// Intervals with the bit stuck (start, end), s: shaded in the speed panels.
    pub stuck: &'a [(f64, f64)],
    /// Intervals with the bit off bottom (start, end), s: shaded in the WOB and TOB panels.
    pub off_bottom: &'a [(f64, f64)],
}

/// Which intervals a panel shades.
#[derive(Clone, Copy, PartialEq)]
enum Shade {
    Stuck,
    OffBottom,
}

const STUCK_SHADE: RGBColor = RGBColor(214, 39, 40);
const OFF_BOTTOM_SHADE: RGBColor = RGBColor(148, 103, 189);
const WINDOW_SHADE: RGBColor = RGBColor(120, 120, 120);

/// One panel: a y-axis label and its curves (column, legend, scale, colour), and the
/// curves drawn only where their column varies (the set points of an operation).
struct Panel {
    ylabel: &'static str,
    shade: Shade,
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
            shade: Shade::Stuck,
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
            shade: Shade::Stuck,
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
            shade: Shade::OffBottom,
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
            shade: Shade::OffBottom,
            curves: vec![("tob_n_m", "torque on bit", 1e-3, RGBColor(255, 127, 14))],
            optional: vec![],
        },
    ];
    if observer {
        v.push(Panel {
            ylabel: "bit speed (rad/s): estimated vs true",
            shade: Shade::Stuck,
            curves: vec![
                ("bit_speed_rad_s", "true", 1.0, RGBColor(214, 39, 40)),
                (
                    "bit_speed_est_rad_s",
                    "observer, now",
                    1.0,
                    RGBColor(31, 119, 180),
                ),
                (
                    "bit_speed_lagged_rad_s",
                    "observer, at lag (drawn at the bit's time)",
                    1.0,
                    RGBColor(44, 160, 44),
                ),
            ],
            optional: vec![],
        });
    }
    v
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, o: &Overview) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let (rows, marks) = (o.rows, o.marks);
    let root = canvas(root, o.title)?;
    let panels = panels(o.observer);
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
        // A flat curve (no torque on bit off bottom) gets a unit band around it, not a
        // band of 1e-9 whose tick labels run off the panel.
        let pad = if hi - lo > 1e-9 * hi.abs().max(lo.abs()).max(1.0) {
            0.05 * (hi - lo)
        } else {
            1.0
        };
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .margin_right(28)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(err)?;
        draw_mesh(&mut chart, "time (s)", panel.ylabel)?;
        let (y0, y1) = (lo - pad, hi + pad);
        // Behind the curves: the metrics window, then the stuck or off-bottom intervals.
        let band = |(a, b): (f64, f64), color: RGBColor, alpha: f64| {
            Rectangle::new(
                [(a.max(t0), y0), (b.min(t1), y1)],
                color.mix(alpha).filled(),
            )
        };
        let window = chart
            .draw_series([band(o.window, WINDOW_SHADE, 0.08)])
            .map_err(err)?;
        if k == 0 {
            window.label("metrics window").legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 5), (x + 18, y + 5)],
                    WINDOW_SHADE.mix(0.3).filled(),
                )
            });
        }
        let (intervals, color, alpha, what) = match panel.shade {
            Shade::Stuck => (o.stuck, STUCK_SHADE, 0.15, "bit stuck"),
            Shade::OffBottom => (o.off_bottom, OFF_BOTTOM_SHADE, 0.3, "bit off bottom"),
        };
        if !intervals.is_empty() {
            chart
                .draw_series(intervals.iter().map(|&i| band(i, color, alpha)))
                .map_err(err)?
                .label(what)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.mix(0.4).filled())
                });
        }
        for (i, m) in marks.iter().enumerate() {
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
            // A lagged estimate is of the bit one lag before its row: drawn at that time.
            let lag = (col == "bit_speed_lagged_rad_s").then(|| column("lag_s"));
            chart
                .draw_series(LineSeries::new(
                    rows.iter()
                        .map(|r| (r[0] - lag.map_or(0.0, |l| r[l]), r[c] * scale))
                        .filter(|&(t, _)| t >= t0),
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
pub fn overview_files(o: &Overview) -> anyhow::Result<(String, Vec<u8>)> {
    let size = if o.observer {
        (SIZE.0, SIZE.1 * 5 / 4)
    } else {
        SIZE
    };
    svg_and_png!(size, |root| draw(root, o))
}

/// The intervals in which a state holds, from the events that switch it on and off, merged
/// where they are closer than `gap`, and at least `gap` wide: a lift-off of a millisecond
/// stays visible on a picture of minutes.
pub fn intervals(
    events: &[drillsim::sim::Event],
    on: drillsim::sim::EventKind,
    off: drillsim::sim::EventKind,
    initially: bool,
    (t0, t1): (f64, f64),
    gap: f64,
) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = vec![];
    let mut since = initially.then_some(t0);
    let close = |a: f64, b: f64, v: &mut Vec<(f64, f64)>| {
        let b = b.max(a + gap);
        match v.last_mut() {
            Some(last) if a - last.1 < gap => last.1 = last.1.max(b),
            _ => v.push((a, b)),
        }
    };
    for e in events {
        if e.kind == on && since.is_none() {
            since = Some(e.time_s);
        } else if e.kind == off {
            if let Some(a) = since.take() {
                close(a, e.time_s, &mut v);
            }
        }
    }
    if let Some(a) = since {
        close(a, t1, &mut v);
    }
    v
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
    let count = shapes.len().min(MODE_PANELS);
    let areas = root.split_evenly(mode_grid(count));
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

/// At most this many mode panels in one figure (the first modes).
const MODE_PANELS: usize = 8;

/// Rows and columns of panels for `count` modes: up to four in a row, so that one or two
/// unstable modes fill their picture rather than a corner of a 2 × 4 grid.
fn mode_grid(count: usize) -> (usize, usize) {
    let columns = count.clamp(1, 4);
    (count.max(1).div_ceil(columns), columns)
}

/// Mode-shape figure as (SVG text, PNG bytes), sized to its panels (400 × 500 px each).
pub fn mode_shapes_files(
    title: &str,
    depth: &[f64],
    omega: &[f64],
    shapes: &[Vec<f64>],
    xlabel: &str,
) -> anyhow::Result<(String, Vec<u8>)> {
    let (rows, columns) = mode_grid(shapes.len().min(MODE_PANELS));
    let size = ((400 * columns).max(800) as u32, (500 * rows + 60) as u32);
    svg_and_png!(size, |root| mode_shapes(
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
        // A gain that varies by less than 1 % of its size is drawn on a ±10 % axis and says
        // so: a flat line on an axis of 4.5879–4.5887 reads as a variation that is not there.
        let size = hi.abs().max(lo.abs()).max(1e-12);
        let flat = hi - lo < 0.01 * size;
        let pad = if flat { 0.1 * size } else { 0.1 * (hi - lo) };
        let mut chart = ChartBuilder::on(area)
            .margin(6)
            .margin_right(28)
            .caption(
                if flat {
                    format!(
                        "{} constant within 1 %: {:.5} … {:.5}",
                        &units[k][..2],
                        lo,
                        hi
                    )
                } else {
                    String::new()
                },
                ("sans-serif", 13),
            )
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
    let root = canvas(root, "bit and rotary table speed")?;
    let areas = root.split_evenly((runs.len().max(1), 1));
    let (cb, ct) = (Column::BitSpeedRadS.index(), Column::TableSpeedRadS.index());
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
        for (col, label, color) in [
            (ct, "rotary table", RGBColor(31, 119, 180)),
            (cb, "bit", RGBColor(214, 39, 40)),
        ] {
            chart
                .draw_series(LineSeries::new(
                    rows.iter().map(|r| (r[0], r[col])),
                    color.stroke_width(1),
                ))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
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

/// The broomstick chart (`drillsim torque-drag`): hook load (kN) and surface torque (kN·m)
/// against bit depth, depth increasing downward; one colour per operation, one line style
/// and shade per friction factor (light and solid for the smallest).
pub fn torque_drag<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    r: &drillsim::analysis::torque_drag::TorqueDragReport,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    use drillsim::analysis::torque_drag::TdOperation;
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let panels = root.split_evenly((1, 2));
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
    ];
    let factors = &r.options.friction_factors;
    let n = factors.len();
    // Dash (size, spacing) per factor; (0, 0) is a solid line.
    let dashes = [(0, 0), (14, 6), (4, 5), (22, 5)];
    let shade = |c: RGBColor, k: usize| {
        let f = if n > 1 {
            0.45 + 0.55 * k as f64 / (n - 1) as f64
        } else {
            1.0
        };
        let mix = |a: u8| (255.0 - (255.0 - a as f64) * f).round() as u8;
        RGBColor(mix(c.0), mix(c.1), mix(c.2))
    };
    let d1 = r.bit_md_m.last().copied().unwrap_or(1.0).max(1.0);
    for (panel, area) in panels.iter().enumerate() {
        let value = |c: &drillsim::analysis::torque_drag::Curve| -> Vec<f64> {
            if panel == 0 {
                c.hook_load_n.iter().map(|v| v * 1e-3).collect()
            } else {
                c.surface_torque_n_m.iter().map(|v| v * 1e-3).collect()
            }
        };
        let (lo, hi) = r
            .curves
            .iter()
            .flat_map(value)
            .fold((0.0f64, f64::NEG_INFINITY), |a, v| (a.0.min(v), a.1.max(v)));
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let pad = 0.04 * (hi - lo);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .margin_right(24)
            .x_label_area_size(44)
            .y_label_area_size(64)
            // Depth increases downward: the y range runs from the bottom (TD) to the top (0).
            .build_cartesian_2d((lo - if lo < 0.0 { pad } else { 0.0 })..(hi + pad), d1..0.0)
            .map_err(err)?;
        draw_mesh(
            &mut chart,
            if panel == 0 {
                "hook load (kN)"
            } else {
                "surface torque (kN·m)"
            },
            "bit measured depth (m)",
        )?;
        for c in &r.curves {
            let k = factors
                .iter()
                .position(|&m| m == c.friction_factor)
                .unwrap_or(0);
            let o = TdOperation::ALL
                .iter()
                .position(|&op| op == c.operation)
                .unwrap_or(0);
            let style = shade(colors[o], k).stroke_width(2);
            let pts: Vec<(f64, f64)> = value(c)
                .into_iter()
                .zip(r.bit_md_m.iter().copied())
                .collect();
            let (size, spacing) = dashes[k % dashes.len()];
            if size == 0 {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(DashedLineSeries::new(pts, size, spacing, style))
                    .map_err(err)?;
            }
        }
        // The legends: the operations' colours on the left, the factors' styles on the right.
        if panel == 0 {
            for (o, op) in TdOperation::ALL.iter().enumerate() {
                let c = colors[o];
                chart
                    .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                    .map_err(err)?
                    .label(op.name())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                    });
            }
        } else {
            for (k, mu) in factors.iter().enumerate() {
                let style = shade(RGBColor(40, 40, 40), k).stroke_width(2);
                let (size, spacing) = dashes[k % dashes.len()];
                chart
                    .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                    .map_err(err)?
                    .label(format!("friction factor {mu}"))
                    .legend(move |(x, y)| {
                        let (size, spacing) = if size == 0 { (24, 0) } else { (size, spacing) };
                        plotters::element::DashedPathElement::new(
                            vec![(x, y), (x + 24, y)],
                            size,
                            spacing,
                            style,
                        )
                    });
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// [`torque_drag`]'s picture as (SVG text, PNG bytes).
pub fn torque_drag_files(
    title: &str,
    r: &drillsim::analysis::torque_drag::TorqueDragReport,
) -> anyhow::Result<(String, Vec<u8>)> {
    svg_and_png!((1400, 800), |root| torque_drag(root, title, r))
}

/// One panel of [`time_panels`]: its y label and its curves (legend, points in time).
pub struct TimePanel {
    pub ylabel: String,
    pub curves: Vec<(String, Vec<(f64, f64)>)>,
}

/// Panels of curves against one time axis, one above the other, with shaded intervals
/// (`drillsim replay`: the estimates of the bit from a record).
pub fn time_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    panels: &[TimePanel],
    shaded: &[(f64, f64)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plot: {e:?}");
    let root = canvas(root, title)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    let all = || {
        panels
            .iter()
            .flat_map(|p| p.curves.iter().flat_map(|c| c.1.iter()))
    };
    let (t0, t1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (t0, t1) = if t0.is_finite() && t1 > t0 {
        (t0, t1)
    } else {
        (0.0, 1.0)
    };
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
    ];
    for (panel, area) in panels.iter().zip(areas) {
        let finite = || {
            panel
                .curves
                .iter()
                .flat_map(|c| c.1.iter())
                .filter(|p| p.1.is_finite())
        };
        let (y0, y1) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.1), a.1.max(p.1))
        });
        let (y0, y1) = if y0.is_finite() && y1 > y0 {
            (y0, y1)
        } else if y0.is_finite() {
            (y0 - 1.0, y0 + 1.0)
        } else {
            (0.0, 1.0)
        };
        let pad = 0.05 * (y1 - y0);
        let mut chart = ChartBuilder::on(&area)
            .margin(8)
            .margin_right(28)
            .x_label_area_size(40)
            .y_label_area_size(72)
            .build_cartesian_2d(t0..t1, (y0 - pad)..(y1 + pad))
            .map_err(err)?;
        draw_mesh(&mut chart, "time (s)", &panel.ylabel)?;
        chart
            .draw_series(shaded.iter().map(|&(a, b)| {
                Rectangle::new(
                    [(a.max(t0), y0 - pad), (b.min(t1), y1 + pad)],
                    STUCK_SHADE.mix(0.12).filled(),
                )
            }))
            .map_err(err)?;
        for (k, (name, points)) in panel.curves.iter().enumerate() {
            let c = colors[k % colors.len()];
            // A NaN (no value yet, a gap) breaks the line.
            for run in points.split(|p| !p.1.is_finite()) {
                chart
                    .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(1)))
                    .map_err(err)?;
            }
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// [`time_panels`] as (SVG text, PNG bytes).
pub fn time_panels_files(
    title: &str,
    panels: &[TimePanel],
    shaded: &[(f64, f64)],
) -> anyhow::Result<(String, Vec<u8>)> {
    let size = (SIZE.0, 300 * panels.len().max(1) as u32 + 60);
    svg_and_png!(size, |root| time_panels(root, title, panels, shaded))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_no_negative_zero_and_enough_digits() {
        assert_eq!(tick_label(-1e-17, tick_decimals(2.0)), "0");
        assert_eq!(tick_label(-0.0, 0), "0");
        assert_eq!(tick_label(-0.5, tick_decimals(2.0)), "-0.5");
        assert_eq!(tick_label(0.25, tick_decimals(2.5)), "0.25");
        assert_eq!(tick_label(15.0, tick_decimals(20.0)), "15");
        assert_eq!(tick_label(120.0, tick_decimals(400.0)), "120");
        assert_eq!(tick_label(4.5883, tick_decimals(1.0)), "4.59");
    }

    fn event(time_s: f64, kind: &str) -> drillsim::sim::Event {
        drillsim::sim::Event {
            time_s,
            kind: drillsim::sim::EventKind::from_name(kind).expect("an event kind"),
            detail: String::new(),
        }
    }

    #[test]
    fn intervals_follow_their_events_merge_and_stay_visible() {
        use drillsim::sim::EventKind as K;
        let ev = [
            event(1.0, "stick"),
            event(2.0, "slip"),
            event(2.05, "stick"),
            event(3.0, "slip"),
            event(5.0, "lift-off"),
            event(5.001, "touch-down"),
            event(8.0, "stick"),
        ];
        // Merged across the 0.05 s gap, open at the end.
        assert_eq!(
            intervals(&ev, K::Stick, K::Slip, false, (0.0, 10.0), 0.1),
            [(1.0, 3.0), (8.0, 10.0)]
        );
        // Stuck from the start; a slip first closes it.
        assert_eq!(
            intervals(&ev[1..2], K::Stick, K::Slip, true, (0.0, 10.0), 0.1),
            [(0.0, 2.0)]
        );
        // A millisecond off bottom is drawn `gap` wide.
        assert_eq!(
            intervals(&ev, K::LiftOff, K::TouchDown, false, (0.0, 10.0), 0.1),
            [(5.0, 5.1)]
        );
    }

    #[test]
    fn mode_pictures_have_as_many_panels_as_modes() {
        assert_eq!(mode_grid(1), (1, 1));
        assert_eq!(mode_grid(2), (1, 2));
        assert_eq!(mode_grid(4), (1, 4));
        assert_eq!(mode_grid(5), (2, 4));
        assert_eq!(mode_grid(8), (2, 4));
    }

    #[test]
    fn the_overview_shows_the_window_and_the_intervals() {
        // Speeds through zero, so that a careless axis would print "-0".
        let rows: Vec<[f64; NCOL]> = (0..=200)
            .map(|i| {
                let mut r = [0.0; NCOL];
                r[0] = 0.05 * i as f64;
                r[column("bit_speed_rad_s")] = (0.3 * i as f64).sin();
                r[column("table_speed_rad_s")] = 0.5;
                r[column("wob_n")] = 1e3 * (0.1 * i as f64).cos();
                r
            })
            .collect();
        let o = Overview {
            rows: &rows,
            title: "test",
            marks: &[],
            observer: false,
            window: (5.0, 10.0),
            stuck: &[(1.0, 2.0)],
            off_bottom: &[(3.0, 3.5)],
        };
        let (svg, png) = overview_files(&o).unwrap();
        for label in ["metrics window", "bit stuck", "bit off bottom"] {
            assert!(svg.contains(label), "no '{label}' in the picture");
        }
        assert!(
            !svg.contains(">-0<") && !svg.contains(">-0.0<"),
            "a -0 tick"
        );
        assert!(png.starts_with(b"\x89PNG"));
    }
}
