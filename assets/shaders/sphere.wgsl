// The unit sphere of rotation axes: a translucent shaded surface, a latitude/longitude grid
// with the z = 0 circle marked, and instanced point sprites for axes and codevectors.
// Colours are written premultiplied, as egui's render pass blends them.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // Unit vector from the sphere's centre towards the camera.
    eye_dir: vec4<f32>,
    // Viewport width and height in pixels, pixels per point, unused.
    viewport: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct SurfaceOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal: vec3<f32>,
};

@vertex
fn vs_surface(@location(0) p: vec3<f32>) -> SurfaceOut {
    var out: SurfaceOut;
    out.position = u.view_proj * vec4<f32>(p, 1.0);
    out.normal = p;
    return out;
}

@fragment
fn fs_surface(in: SurfaceOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let facing = dot(n, u.eye_dir.xyz);
    let light = normalize(u.eye_dir.xyz + vec3<f32>(0.4, -0.3, 0.8));
    let shade = 0.55 + 0.45 * max(dot(n, light), 0.0);
    let rim = pow(1.0 - abs(facing), 3.0) * 0.25;
    let base = vec3<f32>(0.55, 0.66, 0.82) * shade + vec3<f32>(rim);
    let alpha = select(0.08, 0.28, facing > 0.0);
    return vec4<f32>(base * alpha, alpha);
}

struct ColourOut {
    @builtin(position) position: vec4<f32>,
    @location(0) colour: vec4<f32>,
};

@vertex
fn vs_lines(@location(0) p: vec3<f32>, @location(1) colour: vec4<f32>) -> ColourOut {
    var out: ColourOut;
    out.position = u.view_proj * vec4<f32>(p, 1.0);
    let front = dot(p, u.eye_dir.xyz) >= 0.0;
    let a = colour.a * select(0.3, 1.0, front);
    out.colour = vec4<f32>(colour.rgb * a, a);
    return out;
}

@fragment
fn fs_colour(in: ColourOut) -> @location(0) vec4<f32> {
    return in.colour;
}

struct PointOut {
    @builtin(position) position: vec4<f32>,
    @location(0) colour: vec4<f32>,
    @location(1) corner: vec2<f32>,
    @location(2) style: f32,
};

@vertex
fn vs_points(
    @builtin(vertex_index) vertex: u32,
    @location(0) centre: vec3<f32>,
    @location(1) size: f32,
    @location(2) colour: vec4<f32>,
    @location(3) style: f32,
) -> PointOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex % 6u];
    var clip = u.view_proj * vec4<f32>(centre, 1.0);
    // `size` is the diameter in points; NDC spans two units across the viewport.
    let pixels = size * u.viewport.z;
    clip.x = clip.x + corner.x * pixels / u.viewport.x * clip.w;
    clip.y = clip.y + corner.y * pixels / u.viewport.y * clip.w;
    var out: PointOut;
    out.position = clip;
    let front = dot(centre, u.eye_dir.xyz) >= -0.02;
    out.colour = vec4<f32>(colour.rgb, colour.a * select(0.3, 1.0, front));
    out.corner = corner;
    out.style = style;
    return out;
}

@fragment
fn fs_points(in: PointOut) -> @location(0) vec4<f32> {
    let r = length(in.corner);
    if (r > 1.0) {
        discard;
    }
    if (in.style > 0.5 && r < 0.62) {
        discard;
    }
    let a = in.colour.a * clamp((1.0 - r) * 6.0, 0.0, 1.0);
    return vec4<f32>(in.colour.rgb * a, a);
}
