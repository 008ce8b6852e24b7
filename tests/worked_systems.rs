//! The worked systems beyond the wing (pendulum on a cart, TORA) end to end on coarse grids.

use tpkit::studies::systems::{pendulum, run_system, tora};

#[test]
fn the_pendulum_and_the_tora_are_stabilised_by_their_tp_designs() {
    // (system, least decay rate, |x(10 s)| / |x(0)| at most)
    for (sys, min_rate, shrink) in [(pendulum(), 4.9, 1e-6), (tora(), 0.05, 0.7)] {
        let x0 = sys.x0.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (rep, cvx, r) = run_system(&sys, 15, 10.0).unwrap();
        assert_eq!(rep.status, "Completed", "{}", sys.name);
        assert!(rep.decay_rate >= min_rate, "{}: rate {}", sys.name, rep.decay_rate);
        assert_eq!(rep.vertices, cvx.vertex_count());
        // The guaranteed rate bounds the decay of the nonlinear loop from inside Ω, up to the
        // Lyapunov matrix's condition number: checked loosely, the state has shrunk a lot.
        assert!(rep.final_state_norm < shrink * x0, "{}: |x(T)| = {} from {x0}", sys.name, rep.final_state_norm);
        assert!(
            r.time_outside_domain < 1e-9 && rep.time_outside_domain < 1e-9,
            "{}: the run left Ω for {} s",
            sys.name,
            r.time_outside_domain
        );
    }
    assert_eq!(pendulum().plant_states(), 2);
}
