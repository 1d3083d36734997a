//! Scenes: each composes only the parts it needs.
