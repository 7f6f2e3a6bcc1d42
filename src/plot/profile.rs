//! `profile.svg`: the path's altitude against the ground beneath it, with
//! the minimum clearance and the altitude limits, over the horizontal
//! distance flown.

use super::axes::{self, Axes, Frame, Scale};
use super::svg::{Anchor, Svg};
use super::PlotError;
use crate::planning::{AltitudeReference, Scenario};

const WIDTH: f64 = 820.0;
const HEIGHT: f64 = 400.0;
/// Ground samples along the whole path.
const GROUND_SAMPLES: usize = 600;
const PATH_COLOUR: &str = "#0b3d91";
const LIMIT_COLOUR: &str = "#d32f2f";
const CLEARANCE_COLOUR: &str = "#e69f00";

/// One ground sample: distance along the path (m) and the ground height.
struct Sample {
    distance: f64,
    ground: f64,
}

/// Cumulative horizontal distance at each vertex.
fn distances(path: &[[f64; 3]]) -> Vec<f64> {
    let mut d = Vec::with_capacity(path.len());
    let mut total = 0.0;
    for (i, p) in path.iter().enumerate() {
        if i > 0 {
            let q = path[i - 1];
            total += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
        }
        d.push(total);
    }
    d
}

/// The ground under the path, sampled evenly by distance (vertices included).
fn ground_under(scenario: &Scenario, path: &[[f64; 3]], at: &[f64]) -> Vec<Sample> {
    let total = at.last().copied().unwrap_or(0.0);
    let step = if total > 0.0 {
        total / GROUND_SAMPLES as f64
    } else {
        1.0
    };
    let mut samples = Vec::with_capacity(GROUND_SAMPLES + path.len());
    for (i, pair) in path.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        let length = at[i + 1] - at[i];
        let n = ((length / step).ceil() as usize).max(1);
        for k in 0..n {
            let t = k as f64 / n as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            samples.push(Sample {
                distance: at[i] + t * length,
                ground: scenario.ground(x, y),
            });
        }
    }
    if let (Some(last), Some(&d)) = (path.last(), at.last()) {
        samples.push(Sample {
            distance: d,
            ground: scenario.ground(last[0], last[1]),
        });
    }
    samples
}

/// The profile of `path` (start, waypoints, goal) over `scenario`.
pub fn profile_svg(
    scenario: &Scenario,
    path: &[[f64; 3]],
    title: &str,
) -> Result<String, PlotError> {
    if path.len() < 2 {
        return Err(PlotError(format!(
            "a profile needs at least 2 points, got {}",
            path.len()
        )));
    }
    let at = distances(path);
    let ground = ground_under(scenario, path, &at);
    let clearance = scenario.min_clearance();
    let limits = *scenario.altitude();
    let limit_at = |g: f64, v: f64| match limits.reference {
        AltitudeReference::Absolute => v,
        AltitudeReference::AboveGround => g + v,
    };

    let mut low = f64::INFINITY;
    let mut high = f64::NEG_INFINITY;
    for s in &ground {
        low = low.min(s.ground).min(limit_at(s.ground, limits.min));
        high = high
            .max(s.ground + clearance)
            .max(limit_at(s.ground, limits.max));
    }
    for p in path {
        low = low.min(p[2]);
        high = high.max(p[2]);
    }
    let pad = (high - low).abs() * 0.05 + 1.0;
    let frame = Frame {
        left: 78.0,
        top: 40.0,
        width: WIDTH - 78.0 - 24.0,
        height: HEIGHT - 40.0 - 80.0,
    };
    let axes = Axes {
        frame,
        x: Scale::linear(0.0, at.last().copied().unwrap_or(0.0)),
        y: Scale::linear(low - pad, high + pad),
    };
    let mut svg = Svg::new(WIDTH, HEIGHT, title);
    axes::title(&mut svg, WIDTH, title);
    axes.draw(
        &mut svg,
        "horizontal distance along the path (m)",
        "altitude (m)",
        true,
    );

    // Ground as a filled area down to the frame's bottom.
    let floor = axes.y.min();
    let mut area: Vec<(f64, f64)> = Vec::with_capacity(ground.len() + 2);
    area.push(axes.point(0.0, floor));
    area.extend(ground.iter().map(|s| axes.point(s.distance, s.ground)));
    area.push(axes.point(at.last().copied().unwrap_or(0.0), floor));
    svg.polygon(
        &area,
        "id=\"ground\" fill=\"#a1887f\" fill-opacity=\"0.6\" stroke=\"#6d4c41\" stroke-width=\"1\"",
    );
    let curve = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        ground
            .iter()
            .map(|s| axes.point(s.distance, f(s)))
            .collect()
    };
    svg.polyline(
        &curve(&|s| s.ground + clearance),
        &format!(
            "id=\"clearance\" stroke=\"{CLEARANCE_COLOUR}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\""
        ),
    );
    let limit_style =
        format!("stroke=\"{LIMIT_COLOUR}\" stroke-width=\"1.5\" stroke-dasharray=\"2 3\"");
    svg.polyline(
        &curve(&|s| limit_at(s.ground, limits.min)),
        &format!("id=\"altitude-min\" {limit_style}"),
    );
    svg.polyline(
        &curve(&|s| limit_at(s.ground, limits.max)),
        &format!("id=\"altitude-max\" {limit_style}"),
    );

    let points: Vec<(f64, f64)> = path
        .iter()
        .zip(&at)
        .map(|(p, &d)| axes.point(d, p[2]))
        .collect();
    svg.polyline(
        &points,
        &format!("id=\"path\" class=\"path\" stroke=\"{PATH_COLOUR}\" stroke-width=\"2.5\" stroke-linejoin=\"round\""),
    );
    svg.group(&format!(
        "id=\"waypoints\" fill=\"#ffffff\" stroke=\"{PATH_COLOUR}\" stroke-width=\"1.5\""
    ));
    for &(x, y) in &points {
        svg.circle(x, y, 3.5, "");
    }
    svg.end_group();

    legend(
        &mut svg,
        frame.left,
        HEIGHT - 18.0,
        clearance,
        &limits.reference,
    );
    Ok(svg.finish())
}

fn legend(svg: &mut Svg, x0: f64, y: f64, clearance: f64, reference: &AltitudeReference) {
    let items = [
        (
            format!("stroke=\"{PATH_COLOUR}\" stroke-width=\"2.5\""),
            "path".to_string(),
        ),
        (
            "stroke=\"#6d4c41\" stroke-width=\"6\" stroke-opacity=\"0.6\"".to_string(),
            "ground".to_string(),
        ),
        (
            format!("stroke=\"{CLEARANCE_COLOUR}\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\""),
            format!("ground + {clearance:.0} m clearance"),
        ),
        (
            format!("stroke=\"{LIMIT_COLOUR}\" stroke-width=\"1.5\" stroke-dasharray=\"2 3\""),
            format!("altitude limits ({})", reference.as_str()),
        ),
    ];
    let mut x = x0;
    for (style, label) in items {
        svg.line(x, y - 4.0, x + 22.0, y - 4.0, &style);
        svg.text(x + 28.0, y, Anchor::Start, &label, "");
        x += 40.0 + 7.0 * label.chars().count() as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_horizontal_and_cumulative() {
        let d = distances(&[[0.0, 0.0, 0.0], [3.0, 4.0, 100.0], [3.0, 10.0, 0.0]]);
        assert_eq!(d, vec![0.0, 5.0, 11.0]);
    }
}
