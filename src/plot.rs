//! Report figures with plotters: SVG (vector, for documents) and PNG (for web pages) of the
//! same drawing. Text uses the bundled DejaVu Sans (assets/, its licence beside it), so PNG
//! rendering needs no system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // A failure leaves the default (no text in PNGs); the SVG is unaffected.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// Draws the legend box (at `SeriesLabelPosition::$pos`) in the house style and presents
/// the figure: the common end of every `draw_*` function.
macro_rules! legend_and_present {
    ($chart:ident, $root:ident, $err:ident, $pos:ident) => {{
        $chart
            .configure_series_labels()
            .position(SeriesLabelPosition::$pos)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err($err)?;
        $root.present().map_err($err)?;
        Ok(())
    }};
}

fn draw_sigma<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    omegas: &[f64],
    curves: &[Vec<f64>],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let db = |x: f64| 20.0 * x.max(1e-300).log10();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in curves {
        for &v in c {
            let d = db(v);
            if d.is_finite() {
                lo = lo.min(d);
                hi = hi.max(d);
            }
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-40.0, 10.0);
    }
    let (lo, hi) = ((lo - 5.0).max(hi - 160.0).min(-10.0), (hi + 5.0).max(5.0));
    let (w0, w1) = (omegas[0], omegas[omegas.len() - 1]);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d((w0..w1).log_scale(), lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("frequency (rad/s)")
        .y_desc("largest singular value (dB)")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    for (i, c) in curves.iter().enumerate().rev() {
        let style = if i == 0 {
            ShapeStyle::from(&BLUE).stroke_width(2)
        } else {
            ShapeStyle::from(&RGBColor(120, 150, 200).mix(0.35)).stroke_width(1)
        };
        let series = chart
            .draw_series(LineSeries::new(
                omegas
                    .iter()
                    .zip(c)
                    .map(|(&w, &v)| (w, db(v).clamp(lo, hi))),
                style,
            ))
            .map_err(err)?;
        if i == 0 {
            series
                .label("nominal")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        } else if i == 1 {
            series.label("samples").legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(120, 150, 200))
            });
        }
    }
    chart
        .draw_series(LineSeries::new(
            [(w0, 0.0), (w1, 0.0)],
            ShapeStyle::from(&RED).stroke_width(1),
        ))
        .map_err(err)?
        .label("bound (0 dB)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    // A weighted transfer rolls off at both ends: the lower middle is where it is not.
    legend_and_present!(chart, root, err, LowerMiddle)
}

/// Draws one figure into `DIR/NAME.svg` and `DIR/NAME.png` (960 × 600) with the same
/// drawing code, generic over the backend; evaluates to the two paths.
macro_rules! svg_and_png {
    ($dir:expr, $name:expr, |$root:ident| $draw:expr) => {{
        register_font();
        let svg = $dir.join(format!("{}.svg", $name));
        let png = $dir.join(format!("{}.png", $name));
        let size = (960, 600);
        {
            let $root = SVGBackend::new(&svg, size).into_drawing_area();
            $draw.map_err(|e| format!("{}: {e}", svg.display()))?;
        }
        {
            let $root = BitMapBackend::new(&png, size).into_drawing_area();
            $draw.map_err(|e| format!("{}: {e}", png.display()))?;
        }
        Ok(vec![svg, png])
    }};
}

/// Writes `DIR/NAME.svg` and `DIR/NAME.png`: σ_max of each curve over `omegas` (rad/s),
/// in dB; `curves[0]` is the nominal one (drawn on top), the others samples.
pub fn sigma_plot(
    dir: &Path,
    name: &str,
    title: &str,
    omegas: &[f64],
    curves: &[Vec<f64>],
) -> Result<Vec<PathBuf>, String> {
    svg_and_png!(dir, name, |root| draw_sigma(root, title, omegas, curves))
}

/// The smallest and largest values of the named series that pass `keep` (`(∞, −∞)` when
/// none does).
fn value_range(series: &[(String, Vec<f64>)], keep: impl Fn(f64) -> bool) -> (f64, f64) {
    series
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .filter(|&x| keep(x))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        })
}

fn draw_time<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    t: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (mut lo, mut hi) = value_range(series, |x| x.is_finite());
    if !lo.is_finite() || hi <= lo {
        let c = if lo.is_finite() { lo } else { 0.0 };
        (lo, hi) = (c - 1.0, c + 1.0);
    }
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    let (t0, t1) = match (t.first(), t.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a, a + 1.0),
        _ => (0.0, 1.0),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    let colors = [BLUE, RED, RGBColor(0, 140, 0), MAGENTA, CYAN, BLACK];
    for (i, (name, v)) in series.iter().enumerate() {
        let color = colors[i % colors.len()];
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(v).map(|(&x, &y)| (x, y.clamp(lo, hi))),
                ShapeStyle::from(&color).stroke_width(1),
            ))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    legend_and_present!(chart, root, err, MiddleRight)
}

/// Writes `DIR/NAME.svg` and `DIR/NAME.png`: each named series against the times `t` (s),
/// in the unit named by `y_desc`, one colour per series.
pub fn time_plot(
    dir: &Path,
    name: &str,
    title: &str,
    y_desc: &str,
    t: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<Vec<PathBuf>, String> {
    svg_and_png!(dir, name, |root| draw_time(root, title, y_desc, t, series))
}

fn draw_psd<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    freqs_hz: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (mut lo, mut hi) = value_range(series, |x| x.is_finite() && x > 0.0);
    if !lo.is_finite() || hi <= lo {
        let c = if lo.is_finite() { lo } else { 1.0 };
        (lo, hi) = (c / 10.0, c * 10.0);
    }
    // A margin of a factor 2 on each side.
    let (lo, hi) = (lo / 2.0, hi * 2.0);
    let (f0, f1) = match (freqs_hz.first(), freqs_hz.last()) {
        (Some(&a), Some(&b)) if b > a && a > 0.0 => (a, b),
        (Some(&a), _) if a > 0.0 => (a / 2.0, a * 2.0),
        _ => (0.01, 1.0),
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d((f0..f1).log_scale(), (lo..hi).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz)")
        .y_desc(y_desc)
        .x_label_formatter(&|x| crate::numfmt::sig(*x, 2))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    // The measurement thin and light, the models bold on top of it.
    let styles = [
        ShapeStyle::from(&RGBColor(110, 110, 110)).stroke_width(1),
        ShapeStyle::from(&RED).stroke_width(2),
        ShapeStyle::from(&BLUE).stroke_width(2),
        ShapeStyle::from(&RGBColor(0, 140, 0)).stroke_width(2),
        ShapeStyle::from(&MAGENTA).stroke_width(2),
    ];
    for (i, (name, v)) in series.iter().enumerate() {
        let style = styles[i % styles.len()];
        chart
            .draw_series(LineSeries::new(
                freqs_hz
                    .iter()
                    .zip(v)
                    .filter(|(_, y)| y.is_finite() && **y > 0.0)
                    .map(|(&x, &y)| (x, y.clamp(lo, hi))),
                style,
            ))
            .map_err(err)?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    legend_and_present!(chart, root, err, LowerLeft)
}

/// Writes `DIR/NAME.svg` and `DIR/NAME.png`: log-log densities against the frequencies
/// `freqs_hz` (Hz), in the unit named by `y_desc`; `series[0]` is the measurement (thin,
/// grey), the others models (bold, one colour each). Non-positive values are not drawn.
pub fn psd_plot(
    dir: &Path,
    name: &str,
    title: &str,
    y_desc: &str,
    freqs_hz: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<Vec<PathBuf>, String> {
    svg_and_png!(dir, name, |root| draw_psd(
        root, title, y_desc, freqs_hz, series
    ))
}
