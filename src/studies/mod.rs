//! The paper's studies, end to end: the aeroelastic wing ([`wing`], paper §5: transformation,
//! hull, Theorem 1, closed loop, figures), the friction models' TP forms ([`friction`], §4),
//! worked systems beyond the paper ([`systems`]: the pendulum on a cart, TORA), and the certified
//! against the observed stability region of a design over a slice of initial states ([`region`]),
//! the conservatism ladder of the LMI conditions on the wing ([`ladder`]), and the design search
//! that looks for the paper's closed-loop figures with verified designs ([`design`]).
//! Re-exported at the crate root as `tpkit::study` and `tpkit::friction`.

pub mod design;
pub mod friction;
pub mod ladder;
pub mod region;
pub mod systems;
pub mod wing;
