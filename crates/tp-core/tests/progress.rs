//! Progress reports of the full-grid stream and of cross sampling reach the installed callback
//! with the right counts (one test: the hook is process-wide).

use std::sync::{Arc, Mutex};
use tp_core::progress::{Progress, with_progress};
use tp_core::*;

#[test]
fn the_stream_and_the_cross_report_their_points() {
    let f = FnModel::new(3, 1, 2, |p, s| s.copy_from_slice(&[1.0 + p[0] * p[1], p[2].sin() * p[0]]));
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 2.0), (-1.0, 1.0)]).unwrap(), &[30, 31, 32]).unwrap();
    let seen: Arc<Mutex<Vec<Progress>>> = Arc::default();
    let sink = seen.clone();
    let stream = HosvdSettings { mask: MaskSource::None, slab_elements: 2000, ..Default::default() };
    let (h, rep) = with_progress(Arc::new(move |p: &Progress| sink.lock().unwrap().push(p.clone())), || {
        let h = hosvd(&f, &grid, &stream).unwrap();
        let rep = hosvd_cross(&f, &grid, &HosvdSettings::default(), &CrossSettings::default()).unwrap().1;
        (h, rep)
    });
    assert_eq!(h.ranks(), &[2, 2, 2]);
    let seen = seen.lock().unwrap();
    // Each pass over the grid ends with a report of all its points.
    let ends: Vec<&Progress> = seen.iter().filter(|p| p.stage == "sampling the grid" && Some(p.done) == p.total).collect();
    assert!(!ends.is_empty(), "{seen:?}");
    assert!(ends.iter().all(|p| p.total == Some(30 * 31 * 32) && p.unit == "points"), "{ends:?}");
    // Counts never go back within a pass.
    let cross: Vec<u64> = seen.iter().filter(|p| p.stage == "cross sampling").map(|p| p.done).collect();
    assert!(cross.windows(2).all(|w| w[1] >= w[0]), "{cross:?}");
    assert_eq!(cross.last().copied(), Some(rep.evaluations));
}
