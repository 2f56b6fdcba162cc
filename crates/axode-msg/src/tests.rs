use super::axode::{ScrewAxis, ScrewAxisArray};
use super::geometry::{Point, Pose, Quaternion, Twist, TwistStamped, Vector3};
use super::sensor::JointState;
use super::std::{ColorRGBA, Header, Time};
use super::visualization::{Marker, MarkerArray, UVCoordinate};
use super::*;

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 12,
            nanosec: 345_678_901,
        },
        frame_id: "base_link".into(),
    }
}

fn round_trip<M: RosMessage + PartialEq + ::std::fmt::Debug>(m: &M) -> Vec<u8> {
    let bytes = to_cdr(m).unwrap();
    assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
    let back: M = from_cdr(&bytes).unwrap();
    assert_eq!(&back, m);
    bytes
}

#[test]
fn clock_bytes_are_ros2_cdr() {
    let c = super::rosgraph::Clock {
        clock: Time {
            sec: 42,
            nanosec: 7,
        },
    };
    assert_eq!(round_trip(&c), [0, 1, 0, 0, 42, 0, 0, 0, 7, 0, 0, 0]);
    assert_eq!(
        super::rosgraph::Clock::dds_type_name(),
        "rosgraph_msgs::msg::dds_::Clock_"
    );
    assert!(super::rosgraph::Clock::SCHEMA.contains("MSG: builtin_interfaces/Time"));
}

#[test]
fn joint_state_bytes_are_ros2_cdr() {
    let js = JointState {
        header: header(),
        name: vec!["crank".into()],
        position: vec![0.5],
        velocity: vec![],
        effort: vec![],
    };
    let b = round_trip(&js);
    // stamp: sec, nanosec; frame_id: length 10 incl. NUL, "base_link\0", pad to 4.
    let mut want = vec![0u8, 1, 0, 0];
    want.extend_from_slice(&12i32.to_le_bytes());
    want.extend_from_slice(&345_678_901u32.to_le_bytes());
    want.extend_from_slice(&10u32.to_le_bytes());
    want.extend_from_slice(b"base_link\0");
    want.extend_from_slice(&[0, 0]); // align 4
    want.extend_from_slice(&1u32.to_le_bytes()); // one name
    want.extend_from_slice(&6u32.to_le_bytes());
    want.extend_from_slice(b"crank\0");
    want.extend_from_slice(&[0, 0]); // align 4
    want.extend_from_slice(&1u32.to_le_bytes()); // one position
                                                 // f64 aligned to 8 in the body (offset after the 4-byte header): body offset now 36.
    want.extend_from_slice(&[0, 0, 0, 0]);
    want.extend_from_slice(&0.5f64.to_le_bytes());
    want.extend_from_slice(&0u32.to_le_bytes());
    want.extend_from_slice(&0u32.to_le_bytes());
    assert_eq!(b, want);
}

#[test]
fn marker_array_round_trips_with_every_jazzy_field() {
    let mut m = Marker {
        header: header(),
        ns: "axes".into(),
        id: 7,
        type_: Marker::LINE_LIST,
        action: Marker::ADD,
        pose: Pose {
            position: Point {
                x: 1.0,
                y: -2.0,
                z: 0.25,
            },
            orientation: Quaternion::default(),
        },
        scale: Vector3 {
            x: 0.01,
            y: 0.0,
            z: 0.0,
        },
        color: ColorRGBA::new(1.0, 0.5, 0.0, 1.0),
        points: vec![
            Point::default(),
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
        ],
        colors: vec![ColorRGBA::new(0.0, 1.0, 0.0, 1.0); 2],
        texture_resource: "embedded://t".into(),
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "1/3 h=0".into(),
        mesh_resource: "package://x/y.stl".into(),
        mesh_use_embedded_materials: true,
        ..Default::default()
    };
    m.texture.format = "png".into();
    m.texture.data = vec![1, 2, 3];
    m.mesh_file.filename = "a.stl".into();
    m.mesh_file.data = vec![9; 5];
    let arr = MarkerArray {
        markers: vec![m.clone(), Marker::default()],
    };
    round_trip(&arr);
}

#[test]
fn twist_and_axes_round_trip() {
    round_trip(&TwistStamped {
        header: header(),
        twist: Twist {
            linear: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            angular: Vector3 {
                x: -1.0,
                y: 0.0,
                z: 0.5,
            },
        },
    });
    round_trip(&ScrewAxisArray {
        header: header(),
        mechanism: "four_bar".into(),
        mobility: 1,
        unit_rate: true,
        residual: 1e-12,
        projection: 0.0,
        free_directions: 0,
        axes: vec![ScrewAxis {
            a: "ground".into(),
            b: "crank".into(),
            motion: ScrewAxis::MOTION_SCREW,
            axis_class: ScrewAxis::CLASS_PRIMARY,
            has_axis: true,
            direction: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 1.0,
            },
            pitch: 0.0,
            rate: 1.0,
            ..Default::default()
        }],
    });
}

#[test]
fn schemas_list_every_dependency_once() {
    fn deps(schema: &str) -> Vec<&str> {
        schema
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect()
    }
    for (schema, want) in [
        (JointState::SCHEMA, 2),
        (TwistStamped::SCHEMA, 4),
        (MarkerArray::SCHEMA, 12),
        (ScrewAxisArray::SCHEMA, 6),
        (super::rosgraph::Clock::SCHEMA, 1),
    ] {
        let d = deps(schema);
        let mut u = d.clone();
        u.sort();
        u.dedup();
        assert_eq!(u.len(), d.len(), "{schema}");
        assert_eq!(d.len(), want, "{d:?}");
        assert_eq!(
            schema.matches(SCHEMA_SEPARATOR).count(),
            want,
            "separator count"
        );
    }
    // Every complex field type of every definition in a schema is itself in the schema.
    for schema in [
        MarkerArray::SCHEMA,
        ScrewAxisArray::SCHEMA,
        TwistStamped::SCHEMA,
    ] {
        let have = deps(schema);
        for line in schema.lines() {
            let line = line.trim();
            if line.is_empty()
                || line.starts_with('#')
                || line.starts_with("MSG:")
                || line.contains('=')
            {
                continue;
            }
            let ty = line
                .split_whitespace()
                .next()
                .unwrap()
                .trim_end_matches("[]");
            if ty.contains('/') {
                assert!(have.contains(&ty), "{ty} missing from schema");
            }
        }
    }
    assert!(MarkerArray::SCHEMA.starts_with("visualization_msgs/Marker[] markers\n"));
    assert_eq!(
        Marker::dds_type_name(),
        "visualization_msgs::msg::dds_::Marker_"
    );
    assert_eq!(ScrewAxisArray::TYPE_NAME, "axode_msgs/msg/ScrewAxisArray");
}

#[test]
fn marker_fields_in_jazzy_order() {
    let fields: Vec<&str> = Marker::DEFINITION
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.contains('='))
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert_eq!(
        fields,
        [
            "header",
            "ns",
            "id",
            "type",
            "action",
            "pose",
            "scale",
            "color",
            "lifetime",
            "frame_locked",
            "points",
            "colors",
            "texture_resource",
            "texture",
            "uv_coordinates",
            "text",
            "mesh_resource",
            "mesh_file",
            "mesh_use_embedded_materials"
        ]
    );
}

#[test]
fn bad_cdr_is_an_error() {
    assert!(from_cdr::<JointState>(&[0, 1]).is_err());
    assert!(from_cdr::<JointState>(&[0, 1, 0, 0, 1]).is_err());
    assert!(from_cdr::<JointState>(&[0, 9, 0, 0, 0, 0, 0, 0]).is_err());
}

#[test]
fn time_from_nanos() {
    assert_eq!(
        Time::from_nanos(-1),
        Time {
            sec: -1,
            nanosec: 999_999_999
        }
    );
    assert_eq!(Time::from_nanos(1_500_000_000).as_secs_f64(), 1.5);
}

#[test]
fn a_reset_marker_is_a_default_one_with_its_buffers_kept() {
    let mut m = Marker {
        header: header(),
        ns: "a/b".into(),
        id: 7,
        type_: Marker::TEXT_VIEW_FACING,
        action: Marker::DELETE,
        pose: Pose {
            position: Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 1.0,
                w: 0.0,
            },
        },
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color: ColorRGBA::new(1.0, 0.0, 0.0, 1.0),
        frame_locked: true,
        points: vec![Point::default(); 3],
        colors: vec![ColorRGBA::new(0.0, 1.0, 0.0, 1.0)],
        texture_resource: "package://t.png".into(),
        uv_coordinates: vec![UVCoordinate { u: 0.5, v: 0.5 }],
        text: "label".into(),
        mesh_resource: "package://m.stl".into(),
        mesh_use_embedded_materials: true,
        ..Default::default()
    };
    m.lifetime.sec = 3;
    m.texture.format.push_str("png");
    m.texture.data.extend([1, 2, 3]);
    m.mesh_file.filename.push_str("m.stl");
    m.mesh_file.data.extend([4, 5]);
    let (points, text) = (m.points.capacity(), m.text.capacity());
    m.reset();
    assert_eq!(m, Marker::default());
    assert_eq!((m.points.capacity(), m.text.capacity()), (points, text));
}

#[test]
fn shared_messages_serialise_as_the_message_and_are_reused_once_released() {
    let arr = MarkerArray {
        markers: vec![Marker {
            header: header(),
            ns: "x".into(),
            ..Default::default()
        }],
    };
    let mut shared = Shared::from(arr.clone());
    assert_eq!(to_cdr(&shared).unwrap(), to_cdr(&arr).unwrap());
    let first = ::std::sync::Arc::as_ptr(&shared.0);
    // A clone still held elsewhere: reuse gives a new, empty message.
    let held = shared.clone();
    assert!(shared.reuse().markers.is_empty());
    assert_ne!(::std::sync::Arc::as_ptr(&shared.0), first);
    drop(held);
    // Released: the same message comes back.
    let second = ::std::sync::Arc::as_ptr(&shared.0);
    shared.reuse().markers.push(Marker::default());
    assert_eq!(::std::sync::Arc::as_ptr(&shared.0), second);
}

/// A small xorshift generator: the random markers below are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> usize {
        (self.next() % n) as usize
    }
    fn f64(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 20.0 - 10.0
    }
    fn f32(&mut self) -> f32 {
        self.f64() as f32
    }
    /// 0..=max characters, some of them multi-byte (odd byte counts shift the alignment
    /// of every later field).
    fn string(&mut self, max: u64) -> String {
        let n = self.below(max + 1);
        (0..n)
            .map(|_| ['a', 'Z', '/', 'é', '軸', '_'][self.below(6)])
            .collect()
    }
    fn header(&mut self) -> Header {
        Header {
            stamp: Time {
                sec: self.next() as i32,
                nanosec: self.next() as u32,
            },
            frame_id: self.string(12),
        }
    }
    fn point(&mut self) -> Point {
        Point {
            x: self.f64(),
            y: self.f64(),
            z: self.f64(),
        }
    }
    fn colour(&mut self) -> ColorRGBA {
        ColorRGBA::new(self.f32(), self.f32(), self.f32(), self.f32())
    }
    fn marker(&mut self) -> Marker {
        let mut m = Marker {
            header: self.header(),
            ns: self.string(20),
            id: self.next() as i32,
            type_: self.below(13) as i32,
            action: [0, 2, 3][self.below(3)],
            pose: Pose {
                position: self.point(),
                orientation: Quaternion {
                    x: self.f64(),
                    y: self.f64(),
                    z: self.f64(),
                    w: self.f64(),
                },
            },
            scale: Vector3 {
                x: self.f64(),
                y: self.f64(),
                z: self.f64(),
            },
            color: self.colour(),
            frame_locked: self.below(2) == 1,
            text: self.string(30),
            texture_resource: self.string(5),
            mesh_resource: self.string(5),
            mesh_use_embedded_materials: self.below(2) == 1,
            ..Default::default()
        };
        m.lifetime.sec = self.next() as i32;
        m.lifetime.nanosec = self.next() as u32;
        m.points = (0..self.below(5)).map(|_| self.point()).collect();
        m.colors = (0..self.below(4)).map(|_| self.colour()).collect();
        m.uv_coordinates = (0..self.below(3))
            .map(|_| UVCoordinate {
                u: self.f32(),
                v: self.f32(),
            })
            .collect();
        m.texture.header = self.header();
        m.texture.format = self.string(4);
        m.texture.data = (0..self.below(9)).map(|_| self.next() as u8).collect();
        m.mesh_file.filename = self.string(7);
        m.mesh_file.data = (0..self.below(9)).map(|_| self.next() as u8).collect();
        m
    }
}

#[test]
fn the_direct_encoder_writes_the_bytes_of_cdr_encoding() {
    use super::cdr::Encoded;
    let serde_body = |arr: &MarkerArray| to_cdr(arr).unwrap()[4..].to_vec();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut enc = Encoded::<MarkerArray>::default();
    let mut lengths = ::std::collections::BTreeSet::new();
    for case in 0..300 {
        let arr = MarkerArray {
            markers: (0..rng.below(6)).map(|_| rng.marker()).collect(),
        };
        enc.encode(&arr);
        let want = serde_body(&arr);
        assert_eq!(enc.body(), &want[..], "case {case}: {arr:?}");
        lengths.insert(want.len() % 16);
        // Through the serializer RustDDS uses, the words give the same bytes again,
        // whatever the body's length modulo 16.
        assert_eq!(to_cdr(&enc).unwrap()[4..], want[..], "case {case}");
        // And they decode as the message.
        let back: MarkerArray = from_cdr(&to_cdr(&enc).unwrap()).unwrap();
        assert_eq!(back, arr);
    }
    assert_eq!(
        lengths.len(),
        16,
        "every tail length was exercised: {lengths:?}"
    );
}

#[test]
fn an_encoded_message_reuses_its_buffer_and_refuses_text_formats() {
    use super::cdr::Encoded;
    let mut rng = Rng(7);
    let big = MarkerArray {
        markers: (0..8).map(|_| rng.marker()).collect(),
    };
    let mut enc = Encoded::of(&big);
    let ptr = enc.body().as_ptr();
    enc.encode(&MarkerArray {
        markers: vec![rng.marker()],
    });
    assert_eq!(
        enc.body().as_ptr(),
        ptr,
        "a smaller message reuses the buffer"
    );
    assert_eq!(to_cdr(&enc).unwrap()[4..], enc.body()[..]);
    let err = serde_json::to_string(&enc).unwrap_err().to_string();
    assert!(err.contains("only a CDR serializer"), "{err}");
    assert_eq!(Encoded::<MarkerArray>::default().body(), &[] as &[u8]);
}

#[test]
fn the_direct_encoder_writes_axis_arrays_and_twists_as_cdr_encoding_does() {
    use super::cdr::Encoded;
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut lengths = ::std::collections::BTreeSet::new();
    for case in 0..300 {
        let v = |rng: &mut Rng| Vector3 {
            x: rng.f64(),
            y: rng.f64(),
            z: rng.f64(),
        };
        let arr = ScrewAxisArray {
            header: rng.header(),
            mechanism: rng.string(9),
            mobility: rng.next() as u32,
            unit_rate: rng.below(2) == 1,
            residual: rng.f64(),
            projection: rng.f64(),
            free_directions: rng.next() as u32,
            axes: (0..rng.below(5))
                .map(|_| ScrewAxis {
                    a: rng.string(7),
                    b: rng.string(7),
                    motion: rng.below(3) as u8,
                    axis_class: rng.below(4) as u8,
                    has_axis: rng.below(2) == 1,
                    direction: v(&mut rng),
                    point: rng.point(),
                    pitch: rng.f64(),
                    rate: rng.f64(),
                    twist: Twist {
                        linear: v(&mut rng),
                        angular: v(&mut rng),
                    },
                })
                .collect(),
        };
        let enc = Encoded::of(&arr);
        let want = to_cdr(&arr).unwrap();
        assert_eq!(enc.body(), &want[4..], "case {case}: {arr:?}");
        assert_eq!(to_cdr(&enc).unwrap(), want, "case {case}");
        lengths.insert(want.len() % 16);
        let tw = TwistStamped {
            header: rng.header(),
            twist: Twist {
                linear: v(&mut rng),
                angular: v(&mut rng),
            },
        };
        assert_eq!(
            Encoded::of(&tw).body(),
            &to_cdr(&tw).unwrap()[4..],
            "case {case}"
        );
    }
    // These bodies end 4-aligned (the doubles after `unit_rate` 8-align what follows):
    // both such tails modulo 16, with and without a last 8-byte word.
    assert_eq!(lengths.len(), 2, "{lengths:?}");
}

#[test]
fn a_big_selection_draws_the_base_pairs_first_up_to_max_pairs() {
    use super::markers::{MarkerBuilder, MarkerStyle};
    use axode_core::analyzer::{Analyzer, PairSelection};
    use axode_core::generate::{Family, Generated};
    // A 10-link scissor lift: 45 pairs, 9 of them with the ground (the base frame).
    let g = Generated::new(Family::ScissorLift, 4, 7);
    let model = axode_core::urdf::load_str(&g.urdf, "scissor.urdf", None).unwrap();
    let mut an = Analyzer::new(model, "", &PairSelection::All).unwrap();
    an.ingest(&[g.driver.as_str()], &[0.01], &[1.0]).unwrap();
    let snap = an.compute().unwrap().clone();
    assert_eq!(snap.pairs.len(), 45);
    let base = snap.base_frame.clone();
    let namespaces = |arr: &MarkerArray| {
        let mut ns: Vec<String> = arr
            .markers
            .iter()
            .filter(|m| m.action == Marker::ADD)
            .map(|m| m.ns.clone())
            .collect();
        ns.dedup();
        ns
    };
    let mut b = MarkerBuilder::new(MarkerStyle {
        max_pairs: 12,
        ..MarkerStyle::default()
    });
    let capped = b.build(&snap, &header());
    assert_eq!(b.pairs_not_drawn(), 33);
    let drawn = namespaces(&capped);
    // The 9 pairs with the base, then the first 3 others in selection order.
    let on_base: Vec<String> = snap
        .pairs
        .iter()
        .filter(|p| p.pair.a_name == base || p.pair.b_name == base)
        .map(|p| p.pair.label())
        .collect();
    let others: Vec<String> = snap
        .pairs
        .iter()
        .filter(|p| p.pair.a_name != base && p.pair.b_name != base)
        .map(|p| p.pair.label())
        .take(3)
        .collect();
    assert_eq!(on_base.len(), 9);
    let mut want: Vec<String> = on_base.iter().chain(&others).cloned().collect();
    let mut got = drawn.clone();
    want.sort();
    got.sort();
    assert_eq!(got, want);
    // No cap: every pair drawn; a smaller cap clears the namespaces it no longer draws.
    b.set_style(MarkerStyle {
        max_pairs: 0,
        ..MarkerStyle::default()
    });
    let all = b.build(&snap, &header());
    assert_eq!((b.pairs_not_drawn(), namespaces(&all).len()), (0, 45));
    b.set_style(MarkerStyle {
        max_pairs: 5,
        ..MarkerStyle::default()
    });
    let five = b.build(&snap, &header());
    assert_eq!((b.pairs_not_drawn(), namespaces(&five).len()), (40, 5));
    let cleared = five
        .markers
        .iter()
        .filter(|m| m.action == Marker::DELETEALL)
        .count();
    assert_eq!(cleared, 40);
}
