//! Where are things, and what sees what? Planar polygons, ray intersection,
//! the BVH with its visibility queries, and seeded sampling.

pub mod bvh;
pub mod intersect;
pub mod polygon;
pub mod sampling;

pub use bvh::{Bvh, BvhOptions, BvhStats, Hit, NO_PRIMITIVE, SEGMENT_T_RANGE, Segment};
pub use polygon::{Aabb, Polygon, point_segment_distance};
pub use sampling::{
    PolygonWarp, Rng, WeightedPoint, cosine_direction, stratified_points, warp_to_polygon,
};
