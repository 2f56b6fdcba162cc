//! `visualization_msgs`: `Marker` in the full Jazzy layout (with `texture_resource`,
//! `texture`, `uv_coordinates` and `mesh_file`) and `MarkerArray`.

use super::geometry::{def_point, def_pose, def_quaternion, def_vector3, Point, Pose, Vector3};
use super::ros_message;
use super::sensor::{def_compressed_image, CompressedImage};
use super::std::{def_color_rgba, def_duration, def_header, def_time, ColorRGBA, Duration, Header};
use serde::{Deserialize, Serialize};

macro_rules! def_uv_coordinate {
    () => {
        "# A texture coordinate, as a ratio of the texture's size in [0, 1].\nfloat32 u\nfloat32 v\n"
    };
}
macro_rules! def_mesh_file {
    () => {
        "# A mesh file sent in the message: its name (for the extension) and its bytes.\nstring filename\nuint8[] data\n"
    };
}
macro_rules! def_marker {
    () => {
        "# A shape for rviz.
int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11
int32 ARROW_STRIP=12

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

std_msgs/Header header
string ns
int32 id
int32 type
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
builtin_interfaces/Duration lifetime
bool frame_locked

geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors

string texture_resource
sensor_msgs/CompressedImage texture
visualization_msgs/UVCoordinate[] uv_coordinates

string text

string mesh_resource
visualization_msgs/MeshFile mesh_file
bool mesh_use_embedded_materials
"
    };
}
macro_rules! def_marker_array {
    () => {
        "visualization_msgs/Marker[] markers\n"
    };
}

/// `visualization_msgs/msg/UVCoordinate`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u in `[0, 1]`.
    pub u: f32,
    /// v in `[0, 1]`.
    pub v: f32,
}
ros_message!(
    UVCoordinate,
    "visualization_msgs",
    "UVCoordinate",
    def_uv_coordinate
);

/// `visualization_msgs/msg/MeshFile`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshFile {
    /// File name (for its extension).
    pub filename: String,
    /// Raw file bytes.
    pub data: Vec<u8>,
}
ros_message!(MeshFile, "visualization_msgs", "MeshFile", def_mesh_file);

/// `visualization_msgs/msg/Marker` (Jazzy layout).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// Namespace; with `id` names the object.
    pub ns: String,
    /// Id within the namespace.
    pub id: i32,
    /// Shape: one of the `Marker::` type constants.
    #[serde(rename = "type")]
    pub type_: i32,
    /// `ADD`, `DELETE` or `DELETEALL`.
    pub action: i32,
    /// Pose in `header.frame_id`.
    pub pose: Pose,
    /// Size (meaning depends on the type).
    pub scale: Vector3,
    /// Colour.
    pub color: ColorRGBA,
    /// 0 = forever.
    pub lifetime: Duration,
    /// Re-transform every frame.
    pub frame_locked: bool,
    /// Points of list and strip types.
    pub points: Vec<Point>,
    /// Per-point colours (empty or one per point).
    pub colors: Vec<ColorRGBA>,
    /// Texture URI.
    pub texture_resource: String,
    /// Embedded texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text of `TEXT_VIEW_FACING`.
    pub text: String,
    /// Mesh URI.
    pub mesh_resource: String,
    /// Embedded mesh.
    pub mesh_file: MeshFile,
    /// Use the mesh's own materials.
    pub mesh_use_embedded_materials: bool,
}
ros_message!(Marker, "visualization_msgs", "Marker", def_marker,
    "std_msgs/Header" => def_header,
    "builtin_interfaces/Time" => def_time,
    "geometry_msgs/Pose" => def_pose,
    "geometry_msgs/Point" => def_point,
    "geometry_msgs/Quaternion" => def_quaternion,
    "geometry_msgs/Vector3" => def_vector3,
    "std_msgs/ColorRGBA" => def_color_rgba,
    "builtin_interfaces/Duration" => def_duration,
    "sensor_msgs/CompressedImage" => def_compressed_image,
    "visualization_msgs/UVCoordinate" => def_uv_coordinate,
    "visualization_msgs/MeshFile" => def_mesh_file);

impl Marker {
    /// An arrow.
    pub const ARROW: i32 = 0;
    /// A box.
    pub const CUBE: i32 = 1;
    /// A sphere (ellipsoid).
    pub const SPHERE: i32 = 2;
    /// A cylinder along its z axis.
    pub const CYLINDER: i32 = 3;
    /// A polyline.
    pub const LINE_STRIP: i32 = 4;
    /// Independent segments, two points each.
    pub const LINE_LIST: i32 = 5;
    /// Boxes at points.
    pub const CUBE_LIST: i32 = 6;
    /// Spheres at points.
    pub const SPHERE_LIST: i32 = 7;
    /// Points.
    pub const POINTS: i32 = 8;
    /// Text facing the camera.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// A mesh.
    pub const MESH_RESOURCE: i32 = 10;
    /// Triangles.
    pub const TRIANGLE_LIST: i32 = 11;
    /// Arrows along a polyline.
    pub const ARROW_STRIP: i32 = 12;
    /// Add or modify.
    pub const ADD: i32 = 0;
    /// Same as ADD.
    pub const MODIFY: i32 = 0;
    /// Delete (ns, id).
    pub const DELETE: i32 = 2;
    /// Delete every object (of `ns`, if not empty).
    pub const DELETEALL: i32 = 3;

    /// Resets every field to its default (`*self == Marker::default()` afterwards) but
    /// keeps the buffers of the strings and vectors, so that a marker reused for the next
    /// array allocates nothing. The destructuring names every field: a field added to the
    /// message cannot be forgotten here.
    pub fn reset(&mut self) {
        let Marker {
            header,
            ns,
            id,
            type_,
            action,
            pose,
            scale,
            color,
            lifetime,
            frame_locked,
            points,
            colors,
            texture_resource,
            texture,
            uv_coordinates,
            text,
            mesh_resource,
            mesh_file,
            mesh_use_embedded_materials,
        } = self;
        header.stamp = Default::default();
        header.frame_id.clear();
        ns.clear();
        *id = 0;
        *type_ = 0;
        *action = 0;
        *pose = Default::default();
        *scale = Default::default();
        *color = Default::default();
        *lifetime = Default::default();
        *frame_locked = false;
        points.clear();
        colors.clear();
        texture_resource.clear();
        texture.header.stamp = Default::default();
        texture.header.frame_id.clear();
        texture.format.clear();
        texture.data.clear();
        uv_coordinates.clear();
        text.clear();
        mesh_resource.clear();
        mesh_file.filename.clear();
        mesh_file.data.clear();
        *mesh_use_embedded_materials = false;
    }
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkerArray {
    /// The markers, applied in order.
    pub markers: Vec<Marker>,
}
ros_message!(MarkerArray, "visualization_msgs", "MarkerArray", def_marker_array,
    "visualization_msgs/Marker" => def_marker,
    "std_msgs/Header" => def_header,
    "builtin_interfaces/Time" => def_time,
    "geometry_msgs/Pose" => def_pose,
    "geometry_msgs/Point" => def_point,
    "geometry_msgs/Quaternion" => def_quaternion,
    "geometry_msgs/Vector3" => def_vector3,
    "std_msgs/ColorRGBA" => def_color_rgba,
    "builtin_interfaces/Duration" => def_duration,
    "sensor_msgs/CompressedImage" => def_compressed_image,
    "visualization_msgs/UVCoordinate" => def_uv_coordinate,
    "visualization_msgs/MeshFile" => def_mesh_file);
