// Instanced unit cubes. Colour goes to an Rgba8Unorm target with the object id in
// its alpha channel (ids are < 256, and unorm8 stores id/255 exactly); linear depth
// (metres along the optical axis, as f32 bits) goes to an R32Uint target, because
// R32Float is not renderable on wgpu's GL backend on Mesa.

struct Camera {
    view_proj: mat4x4<f32>,
    view: mat4x4<f32>,
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> cam: Camera;

struct Instance {
    @location(0) m0: vec4<f32>,
    @location(1) m1: vec4<f32>,
    @location(2) m2: vec4<f32>,
    @location(3) m3: vec4<f32>,
    @location(4) color: vec4<f32>,
    @location(5) id: u32,
};

struct VOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec3<f32>,
    @location(1) view_depth: f32,
    @location(2) @interpolate(flat) id: u32,
};

// Six faces, each a quad of two triangles, of the cube [-1, 1]^3.
var<private> FACE_NORMAL: array<vec3<f32>, 6> = array<vec3<f32>, 6>(
    vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(-1.0, 0.0, 0.0),
    vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, -1.0, 0.0),
    vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(0.0, 0.0, -1.0),
);
var<private> FACE_U: array<vec3<f32>, 6> = array<vec3<f32>, 6>(
    vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0),
    vec3<f32>(0.0, 0.0, 1.0), vec3<f32>(1.0, 0.0, 0.0),
    vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0),
);
var<private> QUAD: array<vec2<f32>, 6> = array<vec2<f32>, 6>(
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
    vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
);

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Instance) -> VOut {
    let face = vi / 6u;
    let n = FACE_NORMAL[face];
    let u = FACE_U[face];
    let v = cross(n, u);
    let q = QUAD[vi % 6u];
    let local = n + q.x * u + q.y * v;
    let model = mat4x4<f32>(inst.m0, inst.m1, inst.m2, inst.m3);
    let world = model * vec4<f32>(local, 1.0);
    // The model is rotation x axis-aligned scale, so the rotated axis is the normal.
    let wn = normalize((model * vec4<f32>(n, 0.0)).xyz);
    let shade = 0.6 + 0.4 * max(dot(wn, cam.light.xyz), 0.0);
    var out: VOut;
    out.pos = cam.view_proj * world;
    out.color = inst.color.rgb * shade;
    out.view_depth = -(cam.view * world).z;
    out.id = inst.id;
    return out;
}

struct FOut {
    @location(0) color: vec4<f32>,
    @location(1) depth: u32,
};

@fragment
fn fs_main(in: VOut) -> FOut {
    var out: FOut;
    out.color = vec4<f32>(in.color, f32(in.id) / 255.0);
    out.depth = bitcast<u32>(in.view_depth);
    return out;
}
