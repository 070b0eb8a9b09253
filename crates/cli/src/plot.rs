//! Log-log error-vs-time plots (plotters, drawn into a buffer and saved as PNG by `image`).

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const W: u32 = 800;
const H: u32 = 560;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // egui's bundled font: no system fonts needed.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// Writes a PNG of each (name, [(seconds, error)]) series on log-log axes.
pub fn error_vs_time(
    path: &Path,
    title: &str,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Result<(), Box<dyn std::error::Error>> {
    register_font();
    let pts = series
        .iter()
        .flat_map(|s| s.1.iter())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return Err("nothing to plot".into());
    }
    let mut buf = vec![255u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(
                ((x0 / 1.5)..(x1 * 1.5)).log_scale(),
                ((y0 / 1.3)..(y1 * 1.3)).log_scale(),
            )?;
        chart
            .configure_mesh()
            .x_desc("GPU time (s)")
            .y_desc("tone-mapped RMSE x100")
            .label_style(("sans-serif", 15))
            .draw()?;
        let colours = [RGBColor(31, 119, 180), RGBColor(255, 127, 14)];
        for ((name, pts), colour) in series.iter().zip(colours) {
            let style = ShapeStyle::from(colour).stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()?;
        root.present()?;
    }
    let img = image::RgbImage::from_raw(W, H, buf).ok_or("plot buffer size")?;
    img.save(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}
