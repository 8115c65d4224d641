//! PNG plots (plotters, bitmap backend, an embedded DejaVu Sans font so no
//! system font library is needed).

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One line of a chart.
pub struct Series<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
}

/// A titled line chart with labelled axes.
pub struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
    /// Horizontal reference lines (value, label).
    pub hlines: Vec<(f64, &'a str)>,
    /// Keep x and y to the same scale (bird's-eye views).
    pub equal_aspect: bool,
}

fn bounds(c: &Chart) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &c.series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
            }
        }
    }
    for &(y, _) in &c.hlines {
        b = (b.0, b.1, b.2.min(y), b.3.max(y));
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |lo: f64, hi: f64| {
        let d = (hi - lo).abs().max(1e-9) * 0.05;
        (lo - d, hi + d)
    };
    let (x0, x1) = pad(b.0, b.1);
    let (y0, y1) = pad(b.2, b.3);
    (x0, x1, y0, y1)
}

/// Draws `chart` into `path` (PNG, `w` x `h` pixels).
pub fn draw(path: &Path, chart: &Chart, w: u32, h: u32) -> anyhow::Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let (mut x0, mut x1, mut y0, mut y1) = bounds(chart);
    if chart.equal_aspect {
        // Widen the narrower axis so one foot is as long on both.
        let plot_w = (w as f64 - 90.0).max(1.0);
        let plot_h = (h as f64 - 90.0).max(1.0);
        let sx = (x1 - x0) / plot_w;
        let sy = (y1 - y0) / plot_h;
        if sx < sy {
            let c = 0.5 * (x0 + x1);
            let half = 0.5 * sy * plot_w;
            (x0, x1) = (c - half, c + half);
        } else {
            let c = 0.5 * (y0 + y1);
            let half = 0.5 * sx * plot_h;
            (y0, y1) = (c - half, c + half);
        }
    }
    let mut c = ChartBuilder::on(&root)
        .caption(chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    c.configure_mesh()
        .x_desc(chart.x_label)
        .y_desc(chart.y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    for &(y, label) in &chart.hlines {
        c.draw_series(LineSeries::new(
            vec![(x0, y), (x1, y)],
            BLACK.mix(0.4).stroke_width(1),
        ))?
        .label(label)
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.4)));
    }
    for s in &chart.series {
        let color = s.color;
        c.draw_series(LineSeries::new(
            s.points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite()),
            color.stroke_width(2),
        ))?
        .label(s.label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

/// A polar plot in the manner of DP capability plots: `pts` are (x, y) =
/// (r sin a, r cos a) with a clockwise from the top (the bow); rings every
/// 10 units up to `r_max`, spokes every 30 deg.
pub fn polar(path: &Path, title: &str, r_max: f64, pts: &[(f64, f64)]) -> anyhow::Result<()> {
    register_font();
    let (w, h) = (900u32, 960u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let r = (r_max / 10.0).ceil() * 10.0;
    let lim = 1.12 * r;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .build_cartesian_2d(-lim..lim, -lim..lim)?;
    let ring = |rr: f64| -> Vec<(f64, f64)> {
        (0..=120)
            .map(|i| {
                let a = i as f64 / 120.0 * std::f64::consts::TAU;
                (rr * a.sin(), rr * a.cos())
            })
            .collect()
    };
    let mut rr = 10.0;
    while rr <= r + 1e-9 {
        c.draw_series(LineSeries::new(ring(rr), BLACK.mix(0.25)))?;
        c.draw_series(std::iter::once(Text::new(
            format!("{rr:.0} kn"),
            (0.02 * r, rr + 0.01 * r),
            ("sans-serif", 13),
        )))?;
        rr += 10.0;
    }
    for k in 0..12 {
        let a = (k as f64 * 30.0).to_radians();
        c.draw_series(LineSeries::new(
            vec![(0.0, 0.0), (r * a.sin(), r * a.cos())],
            BLACK.mix(0.2),
        ))?;
        let label = match k {
            0 => "0 (ahead)".to_string(),
            3 => "90 (starboard)".to_string(),
            6 => "180 (astern)".to_string(),
            9 => "270 (port)".to_string(),
            _ => format!("{}", k * 30),
        };
        // Labels on the right start further in, so they stay on the canvas.
        let shift = if a.sin() > 0.3 { 0.14 * r } else { 0.06 * r };
        c.draw_series(std::iter::once(Text::new(
            label,
            (1.04 * r * a.sin() - shift, 1.06 * r * a.cos()),
            ("sans-serif", 14),
        )))?;
    }
    c.draw_series(std::iter::once(Polygon::new(pts.to_vec(), BLUE_.mix(0.15))))?;
    c.draw_series(LineSeries::new(pts.iter().copied(), BLUE_.stroke_width(3)))?;
    c.draw_series(
        pts.iter()
            .map(|&(x, y)| Circle::new((x, y), 4, BLUE_.filled())),
    )?;
    root.present()?;
    Ok(())
}

pub const BLUE_: RGBColor = RGBColor(31, 119, 180);
pub const ORANGE_: RGBColor = RGBColor(255, 127, 14);
pub const GREEN_: RGBColor = RGBColor(44, 160, 44);
pub const RED_: RGBColor = RGBColor(214, 39, 40);
pub const GREY_: RGBColor = RGBColor(150, 150, 150);
