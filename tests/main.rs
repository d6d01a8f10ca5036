//! Integration tests, one binary (one link); a module per stage.

mod accuracy;
mod charts;
mod classic;
mod clustering;
mod energy;
mod experiment;
mod form_factor;
mod geometry;
mod gpu_hemicube;
mod hierarchy;
mod live;
mod mesh;
mod params;
mod render;
mod scene;
mod suite;
