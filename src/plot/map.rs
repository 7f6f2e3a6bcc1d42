//! `map.svg`: the plan seen from above — shaded terrain, obstacles, start,
//! goal, waypoints and the path.

use super::svg::{Anchor, Svg};
use super::terrain_view::terrain_canvas;
use super::PlotError;
use crate::planning::{Obstacle, Scenario};

const PATH_COLOUR: &str = "#0b3d91";
const OBSTACLE_FILL: &str =
    "fill=\"#d32f2f\" fill-opacity=\"0.35\" stroke=\"#b71c1c\" stroke-width=\"1.5\"";
const START_STYLE: &str = "fill=\"#2e7d32\" stroke=\"#ffffff\" stroke-width=\"2\"";
const GOAL_STYLE: &str = "fill=\"#111111\" stroke=\"#ffffff\" stroke-width=\"2\"";

/// The map of `scenario` with `path` (start, waypoints, goal; `None` before
/// a job has a result).
pub fn map_svg(
    scenario: &Scenario,
    path: Option<&[[f64; 3]]>,
    title: &str,
) -> Result<String, PlotError> {
    let mut canvas = terrain_canvas(scenario.terrain(), title)?;
    let axes = canvas.axes;
    let f = axes.frame;
    let px_per_m = f.width / (axes.x.max() - axes.x.min());
    let svg = &mut canvas.svg;
    svg.raw(&format!(
        "<defs><clipPath id=\"plot-area\"><rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\"/></clipPath></defs>",
        f.left, f.top, f.width, f.height
    ));
    svg.group("clip-path=\"url(#plot-area)\"");

    svg.group("id=\"obstacles\"");
    for obstacle in scenario.obstacles() {
        match obstacle {
            Obstacle::Cylinder { center, radius, .. } => {
                let (x, y) = axes.point(center[0], center[1]);
                svg.circle(x, y, radius * px_per_m, OBSTACLE_FILL);
            }
            Obstacle::Sphere { center, radius } => {
                let (x, y) = axes.point(center[0], center[1]);
                svg.circle(
                    x,
                    y,
                    radius * px_per_m,
                    &format!("{OBSTACLE_FILL} stroke-dasharray=\"5 3\""),
                );
            }
        }
    }
    svg.end_group();

    if let Some(path) = path {
        let points: Vec<(f64, f64)> = path.iter().map(|p| axes.point(p[0], p[1])).collect();
        // A white casing keeps the line visible on any terrain colour.
        svg.polyline(
            &points,
            "stroke=\"#ffffff\" stroke-width=\"5\" stroke-linejoin=\"round\" stroke-opacity=\"0.8\"",
        );
        svg.polyline(
            &points,
            &format!(
                "id=\"path\" class=\"path\" stroke=\"{PATH_COLOUR}\" stroke-width=\"2.5\" stroke-linejoin=\"round\""
            ),
        );
        svg.group(&format!(
            "id=\"waypoints\" fill=\"#ffffff\" stroke=\"{PATH_COLOUR}\" stroke-width=\"1.5\""
        ));
        if points.len() > 2 {
            for &(x, y) in &points[1..points.len() - 1] {
                svg.circle(x, y, 3.5, "");
            }
        }
        svg.end_group();
    }
    let start = scenario.start();
    let goal = scenario.goal();
    let (sx, sy) = axes.point(start.x, start.y);
    let (gx, gy) = axes.point(goal.x, goal.y);
    svg.circle(sx, sy, 7.0, &format!("id=\"start\" {START_STYLE}"));
    svg.rect(
        gx - 6.5,
        gy - 6.5,
        13.0,
        13.0,
        &format!("id=\"goal\" {GOAL_STYLE}"),
    );
    svg.end_group();

    legend(
        svg,
        f.right() + 24.0,
        canvas.legend_top,
        path.is_some(),
        !scenario.obstacles().is_empty(),
    );
    Ok(canvas.svg.finish())
}

fn legend(svg: &mut Svg, x: f64, top: f64, has_path: bool, has_obstacles: bool) {
    let mut y = top;
    let label = |svg: &mut Svg, y: f64, text: &str| {
        svg.text(x + 22.0, y + 4.0, Anchor::Start, text, "");
    };
    svg.circle(x + 7.0, y, 6.0, START_STYLE);
    label(svg, y, "start");
    y += 20.0;
    svg.rect(x + 1.5, y - 5.5, 11.0, 11.0, GOAL_STYLE);
    label(svg, y, "goal");
    y += 20.0;
    if has_path {
        svg.line(
            x,
            y,
            x + 14.0,
            y,
            &format!("stroke=\"{PATH_COLOUR}\" stroke-width=\"2.5\""),
        );
        svg.circle(
            x + 7.0,
            y,
            3.5,
            &format!("fill=\"#ffffff\" stroke=\"{PATH_COLOUR}\" stroke-width=\"1.5\""),
        );
        label(svg, y, "path, waypoints");
        y += 20.0;
    }
    if has_obstacles {
        svg.circle(x + 7.0, y, 6.0, OBSTACLE_FILL);
        label(svg, y, "obstacle");
    }
}
