//! Integration tests, one binary (one link); a module per stage.
mod experiment;
mod geometry;
