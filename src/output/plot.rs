//! SVG line plots of measured curves (plotters).

use std::path::Path;

use plotters::prelude::*;

/// One curve to draw: legend label and (x, y) points.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

pub struct LinePlot<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

pub fn line_plot_svg(path: &Path, plot: &LinePlot) -> anyhow::Result<()> {
    let finite = |v: f64| v.is_finite();
    let xs = plot.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)).filter(|v| finite(*v));
    let ys = plot.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).filter(|v| finite(*v));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (x0, x1) = if x0.is_finite() && x1 > x0 { (x0.min(0.0), x1 * 1.05) } else { (0.0, 1.0) };
    let (y0, y1) = if y0.is_finite() && y1 > y0 { (y0.min(0.0), y1 * 1.08) } else { (0.0, 1.0) };
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(plot.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart.configure_mesh().x_desc(plot.x_label).y_desc(plot.y_label).draw()?;
        for (k, s) in plot.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let points = s.points.iter().cloned().filter(|p| finite(p.0) && finite(p.1));
            let drawn = chart.draw_series(LineSeries::new(points, color.stroke_width(2)))?;
            if !s.label.is_empty() {
                drawn
                    .label(s.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
            }
        }
        if plot.series.iter().any(|s| !s.label.is_empty()) {
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}

/// A parity plot (predicted against target) with the 1:1 line, like the paper's Fig. 7.
pub fn parity_plot_svg(
    path: &Path,
    title: &str,
    quantity: &str,
    target: &[f64],
    predicted: &[f64],
) -> anyhow::Result<()> {
    let values = target.iter().chain(predicted).copied().filter(|v| v.is_finite());
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)) } else { (0.0, 1.0) };
    let root = SVGBackend::new(path, (640, 600)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(lo..hi, lo..hi)?;
        chart.configure_mesh().x_desc(format!("target {quantity}")).y_desc(format!("predicted {quantity}")).draw()?;
        chart.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.stroke_width(1)))?;
        let points = target.iter().zip(predicted).filter(|(a, b)| a.is_finite() && b.is_finite());
        chart.draw_series(points.map(|(&a, &b)| Circle::new((a, b), 3, PALETTE[0].filled())))?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}

/// Red for a positive value (experiment above the model), blue for negative,
/// white at zero, saturating at ±`limit`.
fn diverging(v: f64, limit: f64) -> RGBColor {
    let t = (v / limit).clamp(-1.0, 1.0);
    let fade = |c: u8, t: f64| (255.0 - (255.0 - c as f64) * t.abs()) as u8;
    if t >= 0.0 {
        RGBColor(fade(214, t), fade(39, t), fade(40, t))
    } else {
        RGBColor(fade(31, t), fade(119, t), fade(180, t))
    }
}

/// A heat map of `values[row][col]` (None: grey, not measured), each cell labelled with its value.
pub fn heat_map_svg(
    path: &Path,
    title: &str,
    rows: &[String],
    cols: &[String],
    values: &[Vec<Option<f64>>],
) -> anyhow::Result<()> {
    const LIMIT: f64 = 5.0;
    let (cell_w, cell_h, left, top) = (130i32, 44i32, 230i32, 90i32);
    let width = (left + cell_w * cols.len() as i32 + 30) as u32;
    let height = (top + cell_h * rows.len() as i32 + 60) as u32;
    let root = SVGBackend::new(path, (width.max(600), height)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        root.draw(&Text::new(title.to_string(), (10, 12), ("sans-serif", 17).into_font()))?;
        for (c, name) in cols.iter().enumerate() {
            let x = left + c as i32 * cell_w + 6;
            root.draw(&Text::new(name.clone(), (x, top - 24), ("sans-serif", 13).into_font()))?;
        }
        for (r, name) in rows.iter().enumerate() {
            let y = top + r as i32 * cell_h;
            root.draw(&Text::new(name.clone(), (10, y + cell_h / 2 - 7), ("sans-serif", 14).into_font()))?;
            for c in 0..cols.len() {
                let x = left + c as i32 * cell_w;
                let v = values.get(r).and_then(|row| row.get(c)).copied().flatten();
                let fill = v.map_or(RGBColor(220, 220, 220), |v| diverging(v, LIMIT));
                root.draw(&Rectangle::new([(x, y), (x + cell_w - 2, y + cell_h - 2)], fill.filled()))?;
                let label = v.map_or("n/a".to_string(), |v| format!("{v:+.1}"));
                root.draw(&Text::new(
                    label,
                    (x + cell_w / 2 - 16, y + cell_h / 2 - 7),
                    ("sans-serif", 14).into_font(),
                ))?;
            }
        }
        let note = format!(
            "cell: (experiment − model) / combined scatter; colour saturates at ±{LIMIT}; n/a: phase not reached"
        );
        root.draw(&Text::new(note, (10, top + cell_h * rows.len() as i32 + 20), ("sans-serif", 12).into_font()))?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}

/// An experimental scatter band (min–max, shaded, with its mean) against model curves.
#[allow(clippy::too_many_arguments)]
pub fn band_plot_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    band_x: &[f64],
    band_min: &[f64],
    band_max: &[f64],
    band_mean: &[f64],
    series: Vec<Series>,
) -> anyhow::Result<()> {
    let finite = |v: &f64| v.is_finite();
    let xs = band_x.iter().chain(series.iter().flat_map(|s| s.points.iter().map(|p| &p.0))).copied().filter(finite);
    let ys = band_max.iter().chain(series.iter().flat_map(|s| s.points.iter().map(|p| &p.1))).copied().filter(finite);
    let x1 = xs.fold(f64::NEG_INFINITY, f64::max);
    let y1 = ys.fold(f64::NEG_INFINITY, f64::max);
    let (x1, y1) = (if x1 > 0.0 { x1 * 1.05 } else { 1.0 }, if y1 > 0.0 { y1 * 1.08 } else { 1.0 });
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..x1, 0.0..y1)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        let mut outline: Vec<(f64, f64)> = band_x.iter().copied().zip(band_max.iter().copied()).collect();
        outline.extend(band_x.iter().copied().zip(band_min.iter().copied()).rev());
        let grey = RGBColor(160, 160, 160);
        chart
            .draw_series(std::iter::once(Polygon::new(outline, grey.mix(0.35).filled())))?
            .label("experiment, min–max of specimens")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], grey.mix(0.35).filled()));
        chart
            .draw_series(LineSeries::new(band_x.iter().copied().zip(band_mean.iter().copied()), BLACK.stroke_width(2)))?
            .label("experiment, mean")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        for (k, s) in series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    s.points.iter().copied().filter(|p| finite(&p.0) && finite(&p.1)),
                    color.stroke_width(2),
                ))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}
