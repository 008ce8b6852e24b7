//! Built-in models.
pub mod wing;
