//! Integration tests, one binary (one link); a module per stage.
mod classic;
mod experiment;
mod geometry;
