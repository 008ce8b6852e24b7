//! Built-in models.
pub mod friction;
pub mod wing;
