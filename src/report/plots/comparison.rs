//! The comparison curves of an optimisation: the optimum against the base, the presets and
//! random designs.

use plotters::prelude::*;

use super::{err, finite, render, Frame, LegendEntry, Mark};
use wetclutch_groove::ComparisonEntry;

/// Colour and line width of a comparison curve.
fn comparison_style(label: &str) -> (RGBColor, u32) {
    match label {
        "optimum" => (RED, 3),
        "base" => (RGBColor(130, 0, 130), 2),
        "radial" => (BLACK, 2),
        "spiral70" => (RGBColor(0, 140, 0), 2),
        _ => (RGBColor(170, 170, 170), 1),
    }
}

/// Total drag torque against speed of every comparison entry (paper Figure 12, docs/model.md §7):
/// the optimum thick, the base design and the presets in colour, the random feasible designs
/// thin and grey. The torque axis is scaled to the optimum, the base and the presets: a random
/// design beyond it is clipped at the top, its clipped points marked there and its peak named
/// in the legend (beside the chart), so that one odd design cannot flatten the curves that
/// matter.
pub fn comparison_svg(entries: &[ComparisonEntry], title: &str) -> Result<String, String> {
    let random = |c: &&ComparisonEntry| c.label.starts_with("random");
    let points = || entries.iter().flat_map(|c| c.curve.iter());
    let x0 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::INFINITY, f64::min);
    let x1 = points()
        .map(|p| finite(p.speed_rpm))
        .fold(f64::NEG_INFINITY, f64::max);
    let x = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    };
    let peak = |c: &ComparisonEntry| {
        c.curve
            .iter()
            .map(|p| finite(p.torque_total_nm))
            .fold(0.0_f64, f64::max)
    };
    let scaled_to = entries
        .iter()
        .filter(|c| !random(c))
        .map(peak)
        .fold(0.0_f64, f64::max);
    // Without a reference curve (never in a run's comparison), every curve sets the scale.
    let top = if scaled_to > 0.0 {
        scaled_to
    } else {
        entries.iter().map(peak).fold(0.0_f64, f64::max)
    };
    let y1 = top.max(1e-6) * 1.08;
    let clipped: Vec<&ComparisonEntry> = entries
        .iter()
        .filter(|c| random(c) && peak(c) > y1)
        .collect();
    let mut legend: Vec<LegendEntry> = entries
        .iter()
        .filter(|c| !random(c))
        .map(|c| {
            let (colour, width) = comparison_style(&c.label);
            LegendEntry::new(c.label.clone(), colour, Mark::Line(width))
        })
        .collect();
    let (grey, _) = comparison_style("random");
    if entries.iter().any(|c| random(&c)) {
        legend.push(LegendEntry::new(
            "random feasible designs",
            grey,
            Mark::Line(1),
        ));
    }
    for c in &clipped {
        legend.push(LegendEntry::new(
            format!("{} off scale (peak {:.2} N·m)", c.label, peak(c)),
            grey,
            Mark::Triangle,
        ));
    }
    // 20 px taller than the other speed charts, for the off-scale marks at the top; the
    // legend's corner is unused: it sits beside the chart.
    let mut frame = Frame::against_speed(
        title,
        x,
        (0.0, y1),
        "total drag torque [N·m]",
        SeriesLabelPosition::UpperRight,
    )
    .with_legend_beside(legend);
    frame.size.1 = 560;
    render(frame, |chart, _| {
        // Random designs first, so the optimum and the references are drawn on top.
        let order = entries
            .iter()
            .filter(random)
            .chain(entries.iter().filter(|c| !random(c)));
        for c in order {
            let (colour, width) = comparison_style(&c.label);
            let pts = c
                .curve
                .iter()
                .map(|p| (finite(p.speed_rpm), finite(p.torque_total_nm).min(y1)));
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(width)))
                .map_err(|e| err(&e))?;
        }
        for c in &clipped {
            chart
                .draw_series(
                    c.curve
                        .iter()
                        .filter(|p| finite(p.torque_total_nm) > y1)
                        .map(|p| TriangleMarker::new((finite(p.speed_rpm), y1), 5, grey.filled())),
                )
                .map_err(|e| err(&e))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(label: &str, peak: f64) -> ComparisonEntry {
        use wetclutch_groove::{CurvePoint, DesignMetrics};
        ComparisonEntry {
            label: label.into(),
            variables: None,
            metrics: DesignMetrics {
                peak_low_speed_torque_nm: peak,
                peak_low_speed_rpm: 600.0,
                torque_high_nm: 1.0,
                sustained_rubbing_rpm: None,
                sweep: None,
                transient_contact_width_rpm: None,
                transient_contact_width_is_bound: false,
                contact_area_coefficient: 0.8,
                constraints: Vec::new(),
                feasible: true,
                robust: None,
            },
            curve: [(100.0, 0.5 * peak), (600.0, peak), (1000.0, 0.8 * peak)]
                .into_iter()
                .map(|(speed_rpm, torque_total_nm)| CurvePoint {
                    speed_rpm,
                    torque_total_nm,
                    torque_viscous_nm: torque_total_nm,
                    torque_collision_nm: 0.0,
                })
                .collect(),
            optimum_change_pct: None,
        }
    }

    /// The x positions of the SVG's text elements that say `needle`.
    fn text_x(svg: &str, needle: &str) -> Vec<f64> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text") && n.text().is_some_and(|t| t.contains(needle)))
            .filter_map(|n| n.attribute("x").and_then(|x| x.parse().ok()))
            .collect()
    }

    #[test]
    fn a_random_design_off_the_references_scale_is_clipped_and_named() {
        let entries = [
            entry("base", 4.2),
            entry("radial", 4.2),
            entry("spiral70", 3.9),
            entry("random-1", 3.0),
            entry("random-2", 14.0),
        ];
        let svg = comparison_svg(&entries, "clipped").unwrap();
        assert!(svg.contains("random-2 off scale (peak 14.00 N·m)"), "{svg}");
        assert!(!svg.contains("random-1 off scale"));
        // The torque axis ends at 1.08 × the largest reference peak (4.2 N·m): its last tick
        // label is at most 4.536, and no label reaches the random design's 14 N·m.
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let ticks: Vec<f64> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().and_then(|t| t.trim().parse::<f64>().ok()))
            .filter(|v| *v < 100.0)
            .collect();
        assert!(ticks.iter().all(|&t| t <= 4.2 * 1.08), "{ticks:?}");
        // The legend is beside the plotting area (which ends at 900 px), not on the curves.
        for label in ["base", "random feasible designs"] {
            let xs = text_x(&svg, label);
            assert!(
                !xs.is_empty() && xs.iter().all(|&x| x >= 900.0),
                "{label}: {xs:?}"
            );
        }
    }

    #[test]
    fn an_empty_comparison_renders() {
        let svg = comparison_svg(&[], "empty").unwrap();
        assert!(svg.starts_with("<svg"));
    }
}
