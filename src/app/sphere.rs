//! The unit sphere of rotation axes, drawn by wgpu inside egui through a paint callback.
//!
//! GPU resources are made once and kept in egui-wgpu's callback resources; the point buffer is
//! rewritten only when the points change (their generation number), not every frame. The sphere
//! is drawn into a texture of its own only when its points, camera or size change, and that
//! texture is laid into every frame: on a software renderer its tens of thousands of dots cost
//! about 45 ms a frame, the copy a few. View maths in glam f32; the axes themselves come from
//! the library in f64.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use eframe::egui_wgpu::{self, wgpu};
use glam::{Mat4, Vec3, Vec4Swizzles};

/// One point sprite: an axis or a codevector.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct PointInstance {
    /// Position on (or inside, for hemisphere codevectors) the unit sphere.
    pub position: [f32; 3],
    /// Diameter in points.
    pub size: f32,
    /// Straight (not premultiplied) RGBA, gamma space.
    pub colour: [f32; 4],
    /// 0 a filled disc, 1 a ring.
    pub style: f32,
    pub padding: [f32; 3],
}

impl PointInstance {
    pub fn disc(position: [f32; 3], size: f32, colour: [f32; 4]) -> PointInstance {
        PointInstance {
            position,
            size,
            colour,
            style: 0.0,
            padding: [0.0; 3],
        }
    }

    pub fn ring(position: [f32; 3], size: f32, colour: [f32; 4]) -> PointInstance {
        PointInstance {
            style: 1.0,
            ..PointInstance::disc(position, size, colour)
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
struct Uniforms {
    view_proj: [[f32; 4]; 4],
    eye_dir: [f32; 4],
    viewport: [f32; 4],
}

/// An orbiting camera around the sphere; z is up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// Angle about z, radians.
    pub yaw: f32,
    /// Elevation above the xy plane, radians.
    pub pitch: f32,
    /// Distance from the centre.
    pub distance: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            yaw: -1.0,
            pitch: 0.55,
            distance: 4.4,
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the centre towards the camera.
    pub fn eye_dir(&self) -> Vec3 {
        Vec3::new(
            self.pitch.cos() * self.yaw.cos(),
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
        )
    }

    /// Clip-from-world for a viewport of the given aspect ratio.
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let eye = self.eye_dir() * self.distance;
        // wgpu's clip space has z in [0, 1] and y up: glam's "directx" convention.
        let projection = glam::camera::rh::proj::directx::perspective(
            28f32.to_radians(),
            aspect.max(1e-3),
            0.1,
            100.0,
        );
        projection * glam::camera::rh::view::look_at_mat4(eye, Vec3::ZERO, Vec3::Z)
    }

    /// Drag to orbit, wheel to zoom.
    pub fn orbit(&mut self, drag: egui::Vec2, scroll: f32) {
        self.yaw -= drag.x * 0.008;
        self.pitch = (self.pitch + drag.y * 0.008).clamp(-1.5, 1.5);
        self.distance = (self.distance * (-scroll * 0.002).exp()).clamp(2.2, 12.0);
    }

    /// Screen position of a point for a viewport `rect`, or None behind the camera.
    pub fn project(&self, rect: egui::Rect, p: Vec3) -> Option<egui::Pos2> {
        let clip = self.clip_from_world(rect.aspect_ratio()) * p.extend(1.0);
        (clip.w > 0.0).then(|| {
            let ndc = clip.xy() / clip.w;
            egui::pos2(
                rect.left() + (ndc.x + 1.0) * 0.5 * rect.width(),
                rect.top() + (1.0 - ndc.y) * 0.5 * rect.height(),
            )
        })
    }
}

/// What one frame draws: the camera and the (shared, rarely changing) points.
pub struct SphereCallback {
    pub camera: OrbitCamera,
    pub points: Arc<Vec<PointInstance>>,
    pub generation: u64,
    /// The sphere's rectangle in points, as the callback was added with: the texture takes
    /// the whole pixels egui draws the callback into, so that it is laid in texel for texel.
    pub rect: egui::Rect,
}

/// The GPU side, made once per renderer.
pub struct SphereResources {
    surface: wgpu::RenderPipeline,
    lines: wgpu::RenderPipeline,
    points: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    sphere_vertices: wgpu::Buffer,
    sphere_indices: wgpu::Buffer,
    sphere_index_count: u32,
    line_vertices: wgpu::Buffer,
    line_vertex_count: u32,
    point_buffer: wgpu::Buffer,
    point_capacity: usize,
    point_count: u32,
    generation: u64,
    /// The format of egui's target, which the sphere's own texture shares.
    format: wgpu::TextureFormat,
    blit: wgpu::RenderPipeline,
    blit_layout: wgpu::BindGroupLayout,
    /// The sphere as last drawn, when it has been.
    drawn: Option<Drawn>,
}

/// The sphere drawn into a texture, and what it was drawn from.
struct Drawn {
    view: wgpu::TextureView,
    bind_group: wgpu::BindGroup,
    size: [u32; 2],
    /// The points' generation and the uniforms it was drawn with.
    from: Option<(u64, Uniforms)>,
}

impl Drawn {
    fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        format: wgpu::TextureFormat,
        size: [u32; 2],
    ) -> Drawn {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sphere drawn"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sphere drawn bind group"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        Drawn {
            view,
            bind_group,
            size,
            from: None,
        }
    }
}

/// Makes the pipelines and meshes and stores them in the renderer; call once at start-up.
pub fn install(render_state: &egui_wgpu::RenderState) {
    let resources = SphereResources::new(&render_state.device, render_state.target_format);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(resources);
}

impl SphereResources {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> SphereResources {
        use wgpu::util::DeviceExt;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("sphere shader"),
            source: wgpu::ShaderSource::Wgsl(
                include_str!("../../assets/shaders/sphere.wgsl").into(),
            ),
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sphere uniforms"),
            size: std::mem::size_of::<Uniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sphere bind group layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sphere bind group"),
            layout: &bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sphere pipeline layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            ..Default::default()
        });
        let pipeline = |label: &str,
                        vs: &str,
                        fs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                        topology: wgpu::PrimitiveTopology| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                multiview_mask: None,
                cache: None,
            })
        };
        let position_layout = wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3],
        };
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: 28,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4],
        };
        let point_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<PointInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32, 2 => Float32x4, 3 => Float32],
        };
        let surface = pipeline(
            "sphere surface",
            "vs_surface",
            "fs_surface",
            &[Some(position_layout)],
            wgpu::PrimitiveTopology::TriangleList,
        );
        let lines = pipeline(
            "sphere grid",
            "vs_lines",
            "fs_colour",
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
        );
        let points = pipeline(
            "axis points",
            "vs_points",
            "fs_points",
            &[Some(point_layout)],
            wgpu::PrimitiveTopology::TriangleList,
        );
        let (vertices, indices) = sphere_mesh(48, 24);
        let sphere_vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let sphere_indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let grid = grid_lines();
        let line_vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sphere grid"),
            contents: bytemuck::cast_slice(&grid),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let point_capacity = 1024;
        let point_buffer = point_buffer(device, point_capacity);
        let (blit, blit_layout) = blit_pipeline(device, format);
        SphereResources {
            surface,
            lines,
            points,
            uniforms,
            bind_group,
            sphere_vertices,
            sphere_indices,
            sphere_index_count: indices.len() as u32,
            line_vertices,
            line_vertex_count: (grid.len() / 7) as u32,
            point_buffer,
            point_capacity,
            point_count: 0,
            generation: u64::MAX,
            format,
            blit,
            blit_layout,
            drawn: None,
        }
    }

    /// Draws the sphere: surface, grid and points.
    fn draw(&self, render_pass: &mut wgpu::RenderPass<'_>) {
        render_pass.set_bind_group(0, &self.bind_group, &[]);
        render_pass.set_pipeline(&self.surface);
        render_pass.set_vertex_buffer(0, self.sphere_vertices.slice(..));
        render_pass.set_index_buffer(self.sphere_indices.slice(..), wgpu::IndexFormat::Uint32);
        render_pass.draw_indexed(0..self.sphere_index_count, 0, 0..1);
        render_pass.set_pipeline(&self.lines);
        render_pass.set_vertex_buffer(0, self.line_vertices.slice(..));
        render_pass.draw(0..self.line_vertex_count, 0..1);
        if self.point_count > 0 {
            render_pass.set_pipeline(&self.points);
            render_pass.set_vertex_buffer(0, self.point_buffer.slice(..));
            render_pass.draw(0..6, 0..self.point_count);
        }
    }
}

/// The pipeline that lays the drawn sphere into egui's pass, and the layout of its texture.
fn blit_pipeline(
    device: &wgpu::Device,
    format: wgpu::TextureFormat,
) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("sphere blit shader"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../../assets/shaders/blit.wgsl").into()),
    });
    let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("sphere drawn layout"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        }],
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("sphere blit layout"),
        bind_group_layouts: &[Some(&bind_group_layout)],
        ..Default::default()
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("sphere blit"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_blit"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_blit"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, bind_group_layout)
}

/// The width and height of a viewport in whole pixels, at least one each (a texture's size).
fn whole_pixels(viewport: &egui::epaint::ViewportInPixels) -> [u32; 2] {
    [viewport.width_px, viewport.height_px].map(|v| u32::try_from(v).unwrap_or(0).max(1))
}

fn point_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("axis points"),
        size: (capacity * std::mem::size_of::<PointInstance>()) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A UV sphere: positions and triangle indices.
fn sphere_mesh(slices: u32, stacks: u32) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut vertices = Vec::new();
    for stack in 0..=stacks {
        let polar = std::f32::consts::PI * stack as f32 / stacks as f32;
        for slice in 0..=slices {
            let azimuth = std::f32::consts::TAU * slice as f32 / slices as f32;
            vertices.push([
                polar.sin() * azimuth.cos(),
                polar.sin() * azimuth.sin(),
                polar.cos(),
            ]);
        }
    }
    let mut indices = Vec::new();
    let row = slices + 1;
    for stack in 0..stacks {
        for slice in 0..slices {
            let a = stack * row + slice;
            let b = a + row;
            indices.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (vertices, indices)
}

/// Latitude and longitude lines every 30°, and the z = 0 circle drawn three times, slightly
/// apart, so that it stands out (wgpu lines are one pixel wide). Flattened xyz rgba.
fn grid_lines() -> Vec<f32> {
    let mut out = Vec::new();
    let grey = [0.30, 0.35, 0.45, 0.45];
    let equator = [0.90, 0.45, 0.10, 1.0];
    let mut segment = |a: [f32; 3], b: [f32; 3], c: [f32; 4]| {
        out.extend_from_slice(&a);
        out.extend_from_slice(&c);
        out.extend_from_slice(&b);
        out.extend_from_slice(&c);
    };
    let steps = 96;
    let circle = |polar: f32, t: f32| {
        let azimuth = std::f32::consts::TAU * t;
        [
            polar.sin() * azimuth.cos(),
            polar.sin() * azimuth.sin(),
            polar.cos(),
        ]
    };
    for latitude in [-60f32, -30.0, 30.0, 60.0] {
        let polar = (90.0 - latitude).to_radians();
        for k in 0..steps {
            segment(
                circle(polar, k as f32 / steps as f32),
                circle(polar, (k + 1) as f32 / steps as f32),
                grey,
            );
        }
    }
    for offset in [-0.004f32, 0.0, 0.004] {
        let polar = std::f32::consts::FRAC_PI_2 + offset;
        for k in 0..steps {
            segment(
                circle(polar, k as f32 / steps as f32),
                circle(polar, (k + 1) as f32 / steps as f32),
                equator,
            );
        }
    }
    for longitude in (0..12).map(|k| k as f32 * 30f32.to_radians()) {
        let meridian = |t: f32| {
            let polar = std::f32::consts::PI * t;
            [
                polar.sin() * longitude.cos(),
                polar.sin() * longitude.sin(),
                polar.cos(),
            ]
        };
        for k in 0..steps / 2 {
            segment(
                meridian(k as f32 / (steps / 2) as f32),
                meridian((k + 1) as f32 / (steps / 2) as f32),
                grey,
            );
        }
    }
    out
}

impl egui_wgpu::CallbackTrait for SphereCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(r) = resources.get_mut::<SphereResources>() else {
            return Vec::new();
        };
        if r.generation != self.generation {
            if self.points.len() > r.point_capacity {
                r.point_capacity = self.points.len().next_power_of_two();
                r.point_buffer = point_buffer(device, r.point_capacity);
            }
            queue.write_buffer(&r.point_buffer, 0, bytemuck::cast_slice(&self.points));
            r.point_count = self.points.len() as u32;
            r.generation = self.generation;
        }
        let ppp = screen.pixels_per_point;
        let [width, height] = [self.rect.width(), self.rect.height()].map(|v| (v * ppp).max(1.0));
        let uniforms = Uniforms {
            view_proj: self
                .camera
                .clip_from_world(width / height)
                .to_cols_array_2d(),
            eye_dir: self.camera.eye_dir().extend(0.0).to_array(),
            viewport: [width, height, ppp, 0.0],
        };
        let largest = device.limits().max_texture_dimension_2d.max(1);
        let viewport =
            egui::epaint::ViewportInPixels::from_points(&self.rect, ppp, screen.size_in_pixels);
        let size = whole_pixels(&viewport).map(|v| v.min(largest));
        if r.drawn.as_ref().is_none_or(|drawn| drawn.size != size) {
            r.drawn = Some(Drawn::new(device, &r.blit_layout, r.format, size));
        }
        let from = Some((self.generation, uniforms));
        if let Some(drawn) = r.drawn.as_ref().filter(|drawn| drawn.from != from) {
            queue.write_buffer(&r.uniforms, 0, bytemuck::bytes_of(&uniforms));
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sphere"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &drawn.view,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                    depth_slice: None,
                })],
                ..Default::default()
            });
            r.draw(&mut pass);
        }
        if let Some(drawn) = r.drawn.as_mut() {
            drawn.from = from;
        }
        Vec::new()
    }

    fn paint(
        &self,
        info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(r) = resources.get::<SphereResources>() else {
            return;
        };
        if let Some(drawn) = &r.drawn {
            debug_assert_eq!(
                whole_pixels(&info.viewport_in_pixels()),
                drawn.size,
                "the sphere's texture is laid into a viewport of another size"
            );
            render_pass.set_pipeline(&r.blit);
            render_pass.set_bind_group(0, &drawn.bind_group, &[]);
            render_pass.draw(0..3, 0..1);
        }
    }
}
