//! The default blueprint: the viewer opens on the 3D scene under the ice, the events log and
//! the thesis' plots, not on an empty or auto-guessed layout.
//!
//! ```text
//! ┌──────────────────────────────┬───────────────────────────────────┐
//! │ 3D: under the ice (NED)      │ depth      │ altitude  │ radiance  │
//! │                              │ shaft      │ fins      │ errors    │
//! ├──────────────────────────────┼───────────────────────────────────┤
//! │ events                       │ tabs: EKF, sensors, MPC, mission  │
//! └──────────────────────────────┴───────────────────────────────────┘
//! ```

use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial3DView,
    Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use crate::series::GROUPS;

/// Plots shown in the grid (the rest go into tabs below it).
const GRID_PLOTS: usize = 6;

fn plot(title: &str, origin: &str) -> ContainerLike {
    TimeSeriesView::new(title)
        .with_origin(origin)
        .with_contents(["$origin/**"])
        .into()
}

/// The blueprint of a floe recording.
pub fn default_blueprint() -> Blueprint {
    let scene = Spatial3DView::new("Under the ice (NED: x north, y east, z down)")
        .with_origin("world")
        .with_contents(["$origin/**"]);
    let events = TextLogView::new("Events")
        .with_origin("events")
        .with_contents(["$origin"]);
    let left = Vertical::new([scene.into(), events.into()]).with_row_shares([0.72, 0.28]);
    let grid = Grid::new(GROUPS[..GRID_PLOTS].iter().map(|g| plot(g.title, g.origin)))
        .with_grid_columns(3);
    let tabs = Tabs::new(GROUPS[GRID_PLOTS..].iter().map(|g| plot(g.title, g.origin)));
    let right = Vertical::new([grid.into(), tabs.into()]).with_row_shares([0.62, 0.38]);
    Blueprint::new(Horizontal::new([left.into(), right.into()]).with_column_shares([0.5, 0.5]))
        .with_blueprint_panel(BlueprintPanel::from_state(
            rerun::blueprint::components::PanelState::Collapsed,
        ))
        .with_selection_panel(SelectionPanel::from_state(
            rerun::blueprint::components::PanelState::Collapsed,
        ))
        .with_time_panel(
            TimePanel::new()
                .with_state(rerun::blueprint::components::PanelState::Collapsed)
                .with_timeline(crate::SIM_TIME),
        )
        .with_auto_views(false)
        .with_auto_layout(false)
}
