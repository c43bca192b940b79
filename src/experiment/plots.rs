//! Training curves as PNG (plotters, bitmap backend, an embedded font so that nothing
//! from the system is needed).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../../assets/fonts/FiraMono-subset.ttf");
const SIZE: (u32, u32) = (900, 500);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded font loads"));
    });
}

/// One line of a chart.
pub struct Line {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];
const HIGHLIGHT: RGBColor = RGBColor(214, 39, 40);
const MUTED: RGBColor = RGBColor(150, 150, 150);

/// Lines over env steps. With `highlight`, that line is drawn thick and red and the others
/// thin and grey (replicates beside their best); otherwise each line gets a colour.
pub fn line_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    lines: &[Line],
    highlight: Option<usize>,
) -> anyhow::Result<()> {
    register_font();
    let fail = |e: &dyn std::fmt::Debug| anyhow::anyhow!("{}: cannot draw: {e:?}", path.display());
    let points = || lines.iter().flat_map(|l| l.points.iter());
    let x_max = points().map(|p| p.0).fold(1.0, f64::max);
    let (mut y_min, mut y_max) = points().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    if y_min > y_max {
        (y_min, y_max) = (0.0, 1.0);
    }
    let pad = ((y_max - y_min) * 0.05).max(1e-3);
    let mut pixels = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, (y_min - pad)..(y_max + pad))
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc("env steps")
            .y_desc(y_label)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .light_line_style(RGBColor(238, 238, 238))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| fail(&e))?;
        // The highlighted line last, so that it is drawn on top.
        let mut order: Vec<usize> = (0..lines.len()).filter(|&i| Some(i) != highlight).collect();
        order.extend(highlight);
        for i in order {
            let line = &lines[i];
            let style = match highlight {
                Some(h) if h == i => HIGHLIGHT.stroke_width(3),
                Some(_) => MUTED.stroke_width(1),
                None => PALETTE[i % PALETTE.len()].stroke_width(2),
            };
            chart
                .draw_series(LineSeries::new(line.points.iter().copied(), style))
                .map_err(|e| fail(&e))?
                .label(&line.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    write_png(path, &pixels, SIZE)
}

/// RGB pixels as a PNG file (written atomically, like every result file).
fn write_png(path: &Path, rgb: &[u8], (width, height): (u32, u32)) -> anyhow::Result<()> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    crate::agent::run::write_atomic(path, &bytes)
}
