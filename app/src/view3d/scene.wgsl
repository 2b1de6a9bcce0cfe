// The robot: Lambert + ambient shading of per-vertex colours, into the offscreen target, opaque
// or (the translucent pipeline) blended by the vertex alpha.
// WebGL2-safe: one uniform buffer (16-byte aligned members), plain vertex attributes.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: unit vector towards the key light, world frame.
    light_dir: vec4<f32>,
    // x: ambient share, y: 1 when the target is not sRGB and the shader must encode gamma itself.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal);
    let key = max(dot(n, u.light_dir.xyz), 0.0);
    // A weak fill from below-behind keeps faces turned from the key light from going flat black.
    let fill = 0.25 * max(-dot(n, u.light_dir.xyz), 0.0);
    let ambient = u.params.x;
    let light = ambient + (1.0 - ambient) * key + ambient * fill;
    var rgb = clamp(in.color.rgb * light, vec3<f32>(0.0), vec3<f32>(1.0));
    if (u.params.y > 0.5) {
        rgb = srgb_from_linear(rgb);
    }
    // Opaque meshes carry alpha 1; the translucent pipeline blends by it.
    return vec4<f32>(rgb, in.color.a);
}
