//! Routes home and their lengths (horizontal, north–east, metres).
//!
//! Two routes back to the launch point, after thesis 2.1.3 ("follow the same tracks back to the
//! starting point, or perhaps choose the shortest route possible"):
//!
//! - **direct**: `[launch]`, the shortest route, used by the Return phase by default;
//! - **retrace**: the waypoints reached so far in reverse order, then the launch point. This is the
//!   route of the abort manoeuvre: it is the only track along which the vehicle has *seen* the ice,
//!   so the abort depth (below the deepest keel seen, [`crate::aborts`]) is known to clear the ice
//!   along it (up to the drift of the estimate); a straight line home may cross keels never seen.
//!
//! Progress along a route is tracked by the supervisor itself (independently of the controller):
//! the next route point is passed when the estimated horizontal position comes within the
//! acceptance radius of it.

/// Horizontal distance between two (north, east) points, m.
pub fn horizontal_distance_m(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The retrace route: `reached` (indices into `waypoints`, in the order reached) reversed, with
/// consecutive repeats removed, then `launch`.
pub fn retrace_route(waypoints: &[[f64; 2]], reached: &[usize], launch: [f64; 2]) -> Vec<[f64; 2]> {
    let mut route: Vec<[f64; 2]> = Vec::with_capacity(reached.len() + 1);
    for &i in reached.iter().rev() {
        let p = waypoints[i];
        if route.last() != Some(&p) {
            route.push(p);
        }
    }
    if route.last() != Some(&launch) {
        route.push(launch);
    }
    route
}

/// Length of the rest of a route from `from`: to `route[next]`, then along the route to its end, m.
/// Zero when `next` is past the end.
pub fn remaining_length_m(from: [f64; 2], route: &[[f64; 2]], next: usize) -> f64 {
    let Some(first) = route.get(next) else {
        return 0.0;
    };
    let mut length = horizontal_distance_m(from, *first);
    for pair in route[next..].windows(2) {
        length += horizontal_distance_m(pair[0], pair[1]);
    }
    length
}
