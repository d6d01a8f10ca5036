// The hemicube on graphics hardware: an item buffer with depth per hemicube
// (five faces in one atlas layer), then a compute pass that adds each pixel's
// delta form factor to the polygon the pixel shows.
//
// Atlas layer: `res` columns; rows 0..res the top face, then the four side
// faces, res/2 rows each, row 0 of a side at the horizon. The CPU hemicube
// (`form_factor::hemicube`) uses the same faces, pixel grid and tags.

// One face of one hemicube: clip = (rx·r, ry·r, near, rw·r) with r the vertex
// relative to the eye.
struct Face {
    rx: vec4<f32>,
    ry: vec4<f32>,
    rw: vec4<f32>,
    // xyz: the hemicube's centre; w: the near-plane distance.
    eye: vec4<f32>,
    // The item left out (the polygon the centre lies on), or 0xffffffff.
    skip: u32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// Tag of a pixel that shows a polygon's back (it hides, and receives nothing).
const BACK: u32 = 0xffffffffu;

@group(0) @binding(0) var<storage, read> faces: array<Face>;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) tag: u32,
}

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) item: u32,
    @builtin(instance_index) face_index: u32,
) -> VertexOut {
    let f = faces[face_index];
    let r = position - f.eye.xyz;
    var out: VertexOut;
    // The polygon's plane seen from the eye: d < 0 is its front.
    let d = dot(normal, r);
    // Left out, or seen exactly edge-on from this vertex: behind the near
    // plane, culled. (A polygon whose plane passes through the centre projects
    // onto a line, its great circle, and covers no pixel centre whatever its
    // f32 rounding; a triangle culled at only some of its vertices collapses
    // to such a sliver.)
    if item == f.skip || d == 0.0 {
        out.clip = vec4<f32>(0.0, 0.0, -1.0, 1.0);
        out.tag = 0u;
        return out;
    }
    out.clip = vec4<f32>(dot(f.rx.xyz, r), dot(f.ry.xyz, r), f.eye.w, dot(f.rw.xyz, r));
    out.tag = select(BACK, item + 1u, d < 0.0);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) u32 {
    return in.tag;
}

// Per pixel of the atlas, its delta form factor in fixed point (units of
// 2^-52), low and high words: exact integer sums, in any order.
@group(0) @binding(1) var items: texture_2d_array<u32>;
@group(0) @binding(2) var<storage, read> deltas: array<vec2<u32>>;
// Per hemicube of the batch, per item, the row entry in the same fixed point.
@group(0) @binding(3) var<storage, read_write> rows: array<atomic<u32>>;
// x: items per row; y: the atlas width (the resolution); z: atlas rows (3·res).
@group(0) @binding(4) var<uniform> dims: vec4<u32>;

@compute @workgroup_size(8, 8, 1)
fn accumulate(@builtin(global_invocation_id) id: vec3<u32>) {
    let res = dims.y;
    if id.x >= res || id.y >= dims.z {
        return;
    }
    let tag = textureLoad(items, vec2<u32>(id.x, id.y), id.z, 0).x;
    if tag == 0u || tag == BACK {
        return;
    }
    let d = deltas[id.y * res + id.x];
    let slot = (id.z * dims.x + (tag - 1u)) * 2u;
    let old = atomicAdd(&rows[slot], d.x);
    // The low word wrapped: carry one into the high word.
    let carry = select(0u, 1u, old + d.x < old);
    if d.y + carry != 0u {
        atomicAdd(&rows[slot + 1u], d.y + carry);
    }
}
