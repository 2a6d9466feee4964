//! The visualisation messages the node writes for RViz and Foxglove:
//! `visualization_msgs/msg/Marker` (ROS 2 Jazzy's fields) and
//! `MarkerArray`, with their CDR encoding.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::NodeError;
use crate::msgs::{Header, RosMessage, Time, finite};

/// `std_msgs/msg/ColorRGBA`, each in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Rgba {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

impl Rgba {
    fn write(&self, w: &mut CdrWriter) {
        for v in [self.r, self.g, self.b, self.a] {
            w.f32(v);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        Ok(Self {
            r: r.f32()?,
            g: r.f32()?,
            b: r.f32()?,
            a: r.f32()?,
        })
    }
}

/// A marker's kind (the `type` constants the node uses).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum MarkerKind {
    /// An arrow from `points[0]` to `points[1]` (`scale`: shaft and head
    /// diameters, head length).
    Arrow = 0,
    /// A sphere at the pose (`scale`: diameters).
    Sphere = 2,
    /// A line through `points` (`scale.x`: the width).
    LineStrip = 4,
}

/// `visualization_msgs/msg/Marker` (ROS 2 Jazzy, Kilted): the fields the
/// node sets, the others written empty.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// The namespace.
    pub ns: String,
    /// The id within the namespace.
    pub id: i32,
    /// The kind (`type`).
    pub kind: i32,
    /// `0`: add or modify, `2`: delete.
    pub action: i32,
    /// `pose.position`.
    pub position: [f64; 3],
    /// `pose.orientation` (x, y, z, w).
    pub orientation: [f64; 4],
    /// `scale`.
    pub scale: [f64; 3],
    /// `color`.
    pub color: Rgba,
    /// `lifetime` (zero: forever).
    pub lifetime: Time,
    /// `points`.
    pub points: Vec<[f64; 3]>,
    /// `text`.
    pub text: String,
}

impl Marker {
    /// A marker of `kind` in `frame` at `stamp`, identity pose, no points.
    pub fn new(frame: &str, stamp: Time, ns: &str, id: i32, kind: MarkerKind) -> Self {
        Self {
            header: Header {
                stamp,
                frame_id: frame.to_string(),
            },
            ns: ns.to_string(),
            id,
            kind: kind as i32,
            action: 0,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            scale: [1.0; 3],
            color: Rgba::default(),
            lifetime: Time::default(),
            points: Vec::new(),
            text: String::new(),
        }
    }

    fn write_fields(&self, w: &mut CdrWriter) {
        self.header.write(w);
        w.string(&self.ns);
        w.i32(self.id);
        w.i32(self.kind);
        w.i32(self.action);
        w.f64s(&self.position);
        w.f64s(&self.orientation);
        w.f64s(&self.scale);
        self.color.write(w);
        self.lifetime.write(w);
        w.u8(0); // frame_locked
        w.u32(u32::try_from(self.points.len()).unwrap_or(u32::MAX));
        for p in &self.points {
            w.f64s(p);
        }
        w.u32(0); // colors
        w.string(""); // texture_resource
        Header::default().write(w); // texture.header
        w.string(""); // texture.format
        w.u32(0); // texture.data
        w.u32(0); // uv_coordinates
        w.string(&self.text);
        w.string(""); // mesh_resource
        w.string(""); // mesh_file.filename
        w.u32(0); // mesh_file.data
        w.u8(0); // mesh_use_embedded_materials
    }

    fn read_fields(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        let t = "visualization_msgs/msg/Marker";
        let header = Header::read(r)?;
        let ns = r.string()?;
        let (id, kind, action) = (r.i32()?, r.i32()?, r.i32()?);
        let position = r.f64s()?;
        let orientation = r.f64s()?;
        let scale = r.f64s()?;
        let color = Rgba::read(r)?;
        let lifetime = Time::read(r)?;
        let _frame_locked = r.u8()?;
        let n = r.count(24)?;
        let points = (0..n)
            .map(|_| r.f64s())
            .collect::<Result<Vec<[f64; 3]>, _>>()?;
        let n = r.count(16)?;
        for _ in 0..n {
            Rgba::read(r)?;
        }
        let _texture_resource = r.string()?;
        Header::read(r)?;
        let _format = r.string()?;
        r.i8_seq()?;
        let n = r.count(8)?;
        for _ in 0..n {
            r.f32()?;
            r.f32()?;
        }
        let text = r.string()?;
        let _mesh_resource = r.string()?;
        let _filename = r.string()?;
        r.i8_seq()?;
        let _embedded = r.u8()?;
        finite(t, "pose.position", &position)?;
        for p in &points {
            finite(t, "points", p)?;
        }
        Ok(Self {
            header,
            ns,
            id,
            kind,
            action,
            position,
            orientation,
            scale,
            color,
            lifetime,
            points,
            text,
        })
    }
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl RosMessage for MarkerArray {
    const TYPE: &'static str = "visualization_msgs/msg/MarkerArray";
    fn write(&self, w: &mut CdrWriter) {
        w.u32(u32::try_from(self.markers.len()).unwrap_or(u32::MAX));
        for m in &self.markers {
            m.write_fields(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self, NodeError> {
        // a marker holds at least its fixed fields (over 150 bytes)
        let n = r.count(150)?;
        let markers = (0..n)
            .map(|_| Marker::read_fields(r))
            .collect::<Result<_, NodeError>>()?;
        Ok(Self { markers })
    }
}
