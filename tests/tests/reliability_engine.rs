//! Issue 9, engine: an unhealthy satellite is never used. Every broadcast record of one GPS
//! satellite in view at TLSE on 2024-01-01 12:00 is marked unhealthy (health 1); the engine runs
//! on the first minutes and must never put that satellite among its lines of sight, while a
//! control run with the records untouched does.

use obs::Sat;

mod unhealthy;
use unhealthy::{run, EPOCHS};

#[test]
fn issue_9_unhealthy_satellite_is_never_used() {
    let control = run(None);
    // A GPS satellite in view over the whole stretch (checked on the control run).
    let sat = Sat::parse("G10").expect("id");
    let seen = control.iter().filter(|(l, _, _)| l.contains(&sat)).count();
    assert_eq!(
        seen, EPOCHS,
        "{sat} is a line of sight at every epoch of the control run"
    );
    let marked = run(Some(sat));
    assert_eq!(marked.len(), EPOCHS);
    for (k, (lines, solved, _)) in marked.iter().enumerate() {
        assert!(!lines.contains(&sat), "epoch {k}: unhealthy {sat} used");
        assert!(*solved, "epoch {k}: the others still solve");
    }
    println!("{sat}: in view {seen}/{EPOCHS} epochs healthy, 0/{EPOCHS} marked unhealthy");
}
