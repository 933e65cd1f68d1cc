// The sphere as last drawn into its own texture, laid into egui's pass texel for texel (the
// texture has the size in whole pixels that egui gives the callback's viewport). Its colours
// are premultiplied already, as egui's render pass blends them.

@group(0) @binding(0) var drawn: texture_2d<f32>;

struct BlitOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_blit(@builtin(vertex_index) vertex: u32) -> BlitOut {
    // One triangle over the whole viewport: uv (0, 0), (2, 0), (0, 2), top left first.
    let uv = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    var out: BlitOut;
    out.position = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs_blit(in: BlitOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(drawn));
    let texel = clamp(vec2<i32>(floor(in.uv * vec2<f32>(size))), vec2<i32>(0), size - vec2<i32>(1));
    return textureLoad(drawn, texel, 0);
}
