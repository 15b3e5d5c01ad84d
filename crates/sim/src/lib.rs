//! The simulation engine of netrobots: communication graphs, controllers and scenarios, turned
//! into one delay system for `netrobots-dde`.

pub mod graph;

pub use graph::{Graph, GraphError};
