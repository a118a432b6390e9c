//! The Rust message types cannot drift from the `.msg` files: field names, types (derived from
//! the Rust field types) and order, and constants, are compared with `msg/msg/*.msg` (package
//! `symtrack_msgs`) and with the embedded standard definitions; the ament package files list
//! every message; schema texts hold each dependency once; CDR bytes match a hand-computed layout.

use std::collections::BTreeSet;
use std::path::PathBuf;

use symtrack::msgs::msgdef::{normalize_type, package_of, parse_msg, short_name};
use symtrack::msgs::schema::{SEPARATOR, definition, known_definitions, split_schema_text};
use symtrack::msgs::*;

struct Described {
    type_name: &'static str,
    definition: &'static str,
    fields: Vec<FieldInfo>,
    constants: Vec<ConstInfo>,
    schema: &'static str,
}

fn describe<M: RosMessage>() -> Described {
    Described {
        type_name: M::TYPE_NAME,
        definition: M::DEFINITION,
        fields: M::fields(),
        constants: M::constants(),
        schema: {
            let info = M::type_info();
            assert_eq!(
                (info.type_name.as_str(), info.schema_encoding.as_str()),
                (M::TYPE_NAME, "ros2msg")
            );
            &info.schema
        },
    }
}

fn all_types() -> Vec<Described> {
    vec![
        describe::<Time>(),
        describe::<Header>(),
        describe::<KeyValue>(),
        describe::<DiagnosticStatus>(),
        describe::<DiagnosticArray>(),
        describe::<Vector3>(),
        describe::<Quaternion>(),
        describe::<Imu>(),
        describe::<Log>(),
        describe::<AccelerationBlock>(),
        describe::<TrainPassage>(),
        describe::<TrackState>(),
        describe::<PsdBands>(),
        describe::<SpectrumDeviation>(),
        describe::<ParameterEstimate>(),
        describe::<TrackStateEstimate>(),
    ]
}

fn msg_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("msg")
}

/// Field (name, normalized type) lists and constant (name, type, value) lists must be equal.
fn check_against(d: &Described, text: &str) {
    let spec = parse_msg(text).unwrap_or_else(|e| panic!("{}: {e}", d.type_name));
    let pkg = package_of(d.type_name);
    let from_msg: Vec<(String, String)> = spec
        .fields
        .iter()
        .map(|f| (f.name.clone(), normalize_type(&f.ros_type, pkg)))
        .collect();
    let from_rust: Vec<(String, String)> = d
        .fields
        .iter()
        .map(|f| (f.name.to_string(), f.ros_type.clone()))
        .collect();
    assert_eq!(
        from_rust, from_msg,
        "{}: Rust fields (left) vs .msg fields (right), in order",
        d.type_name
    );
    let c_msg: Vec<(String, String, String)> = spec
        .constants
        .iter()
        .map(|c| {
            (
                c.name.clone(),
                normalize_type(&c.ros_type, pkg),
                c.value.clone(),
            )
        })
        .collect();
    let c_rust: Vec<(String, String, String)> = d
        .constants
        .iter()
        .map(|c| (c.name.to_string(), c.ros_type.clone(), c.value.clone()))
        .collect();
    assert_eq!(
        c_rust, c_msg,
        "{}: Rust constants (left) vs .msg constants (right)",
        d.type_name
    );
}

#[test]
fn symtrack_msgs_files_match_the_rust_types() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(msg_dir().join("msg"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .collect();
    files.sort();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "AccelerationBlock",
            "ParameterEstimate",
            "PsdBands",
            "SpectrumDeviation",
            "TrackState",
            "TrackStateEstimate",
            "TrainPassage"
        ]
    );
    let types = all_types();
    for (path, name) in files.iter().zip(&names) {
        let full = format!("symtrack_msgs/msg/{name}");
        let d = types
            .iter()
            .find(|d| d.type_name == full)
            .unwrap_or_else(|| panic!("no Rust type for {full}"));
        let text = std::fs::read_to_string(path).unwrap();
        assert_eq!(
            d.definition, text,
            "{full}: DEFINITION is the file verbatim"
        );
        check_against(d, &text);
    }
    let ours = types
        .iter()
        .filter(|d| d.type_name.starts_with("symtrack_msgs/"))
        .count();
    assert_eq!(
        ours,
        files.len(),
        "every symtrack_msgs Rust type has a .msg file"
    );
}

#[test]
fn standard_types_match_their_embedded_definitions() {
    // The standard definitions are checked field by field against the real interfaces by
    // tests/bag_python.rs (rosbags' Jazzy typestore decodes and re-encodes our bytes).
    for d in all_types()
        .iter()
        .filter(|d| !d.type_name.starts_with("symtrack_msgs/"))
    {
        check_against(d, d.definition);
    }
    let expected_fields = |t: &str| -> Vec<String> {
        let d = all_types().into_iter().find(|d| d.type_name == t).unwrap();
        d.fields
            .iter()
            .map(|f| format!("{} {}", f.ros_type, f.name))
            .collect()
    };
    assert_eq!(
        expected_fields("builtin_interfaces/msg/Time"),
        ["int32 sec", "uint32 nanosec"]
    );
    assert_eq!(
        expected_fields("std_msgs/msg/Header"),
        ["builtin_interfaces/Time stamp", "string frame_id"]
    );
    assert_eq!(
        expected_fields("sensor_msgs/msg/Imu"),
        [
            "std_msgs/Header header",
            "geometry_msgs/Quaternion orientation",
            "float64[9] orientation_covariance",
            "geometry_msgs/Vector3 angular_velocity",
            "float64[9] angular_velocity_covariance",
            "geometry_msgs/Vector3 linear_acceleration",
            "float64[9] linear_acceleration_covariance",
        ]
    );
    assert_eq!(
        expected_fields("diagnostic_msgs/msg/DiagnosticStatus"),
        [
            "uint8 level",
            "string name",
            "string message",
            "string hardware_id",
            "diagnostic_msgs/KeyValue[] values"
        ]
    );
}

#[test]
fn ament_package_lists_every_message_and_dependency() {
    let cmake = std::fs::read_to_string(msg_dir().join("CMakeLists.txt")).unwrap();
    let pkg = std::fs::read_to_string(msg_dir().join("package.xml")).unwrap();
    assert!(cmake.contains("project(symtrack_msgs)"));
    assert!(pkg.contains("<name>symtrack_msgs</name>"));
    assert!(pkg.contains("<member_of_group>rosidl_interface_packages</member_of_group>"));
    assert!(pkg.contains("<buildtool_depend>rosidl_default_generators</buildtool_depend>"));
    assert!(pkg.contains("<exec_depend>rosidl_default_runtime</exec_depend>"));
    let mut used_pkgs = BTreeSet::new();
    for d in all_types()
        .iter()
        .filter(|d| d.type_name.starts_with("symtrack_msgs/"))
    {
        let stem = d.type_name.rsplit('/').next().unwrap();
        assert!(
            cmake.contains(&format!("\"msg/{stem}.msg\"")),
            "CMakeLists.txt lists msg/{stem}.msg"
        );
        for dep in parse_msg(d.definition)
            .unwrap()
            .dependencies("symtrack_msgs")
        {
            used_pkgs.insert(package_of(&dep).to_string());
        }
    }
    used_pkgs.remove("symtrack_msgs");
    assert_eq!(
        used_pkgs.iter().map(String::as_str).collect::<Vec<_>>(),
        ["builtin_interfaces", "std_msgs"]
    );
    for p in &used_pkgs {
        assert!(
            pkg.contains(&format!("<depend>{p}</depend>")),
            "package.xml depends on {p}"
        );
        assert!(
            cmake.contains(&format!("find_package({p} REQUIRED)")),
            "CMakeLists finds {p}"
        );
        assert!(cmake.contains(p.as_str()), "DEPENDENCIES lists {p}");
    }
}

#[test]
fn schemas_hold_the_definition_and_every_dependency_once() {
    assert_eq!(SEPARATOR.len(), 80);
    for d in all_types() {
        let blocks = split_schema_text(d.schema);
        assert!(blocks[0].0.is_none());
        assert_eq!(
            blocks[0].1.trim_end(),
            d.definition.trim_end(),
            "{}: root block",
            d.type_name
        );
        // Transitive closure of the dependencies.
        let mut want = BTreeSet::new();
        let mut todo = vec![short_name(d.type_name)];
        while let Some(t) = todo.pop() {
            for dep in parse_msg(definition(&t).unwrap())
                .unwrap()
                .dependencies(package_of(&t))
            {
                if want.insert(dep.clone()) {
                    todo.push(dep);
                }
            }
        }
        let got: Vec<String> = blocks[1..].iter().map(|b| b.0.clone().unwrap()).collect();
        let got_set: BTreeSet<String> = got.iter().cloned().collect();
        assert_eq!(
            got.len(),
            got_set.len(),
            "{}: a dependency repeated",
            d.type_name
        );
        assert_eq!(got_set, want, "{}: dependency blocks", d.type_name);
        for (name, text) in &blocks[1..] {
            let name = name.as_ref().unwrap();
            assert_eq!(
                text.trim_end(),
                definition(name).unwrap().trim_end(),
                "{}: block {name}",
                d.type_name
            );
        }
    }
    assert_eq!(known_definitions().len(), all_types().len());
}

#[test]
fn cdr_layout_matches_hand_computed_bytes() {
    let m = AccelerationBlock {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "f".into(),
        },
        sensor_id: "ab".into(),
        axis: AccelerationBlock::AXIS_Z,
        sample_rate_hz: 0.5,
        sequence: 7,
        full_scale_mps2: 2.0,
        samples_mps2: vec![1.0, -1.0],
    };
    #[rustfmt::skip]
    let want: Vec<u8> = [
        &[0x00, 0x01, 0x00, 0x00][..],            // CDR_LE encapsulation
        &[1, 0, 0, 0, 2, 0, 0, 0],                 // body 0: stamp.sec, stamp.nanosec
        &[2, 0, 0, 0, b'f', 0],                    // 8: frame_id, length incl. NUL -> 14
        &[0, 0],                                   // pad to 16
        &[3, 0, 0, 0, b'a', b'b', 0],              // 16: sensor_id -> 23
        &[2],                                      // 23: axis
        &0.5f64.to_le_bytes(),                     // 24: sample_rate_hz (8-aligned)
        &7u64.to_le_bytes(),                       // 32: sequence
        &2.0f32.to_le_bytes(),                     // 40: full_scale_mps2
        &[2, 0, 0, 0],                             // 44: samples count
        &1.0f32.to_le_bytes(), &(-1.0f32).to_le_bytes(), // 48..56
    ].concat();
    assert_eq!(m.to_cdr(), want);
    assert_eq!(AccelerationBlock::from_cdr(&want).unwrap(), m);

    // float64 after a 1-byte field needs 7 padding bytes; fixed arrays have no count.
    let q = Imu {
        orientation_covariance: [0.25; 9],
        ..Imu::default()
    };
    let b = q.to_cdr();
    // header: 8 (stamp) + 4 (len 1) + 1 (NUL) = 13 -> pad to 16; quaternion 16..48; covariance 48..120.
    assert_eq!(b.len(), 4 + 16 + 32 + 72 + 24 + 72 + 24 + 72);
    assert_eq!(
        &b[4 + 16 + 24..4 + 16 + 32],
        &1.0f64.to_le_bytes(),
        "Quaternion default w = 1"
    );
    assert_eq!(&b[4 + 48..4 + 56], &0.25f64.to_le_bytes());
    assert_eq!(Imu::from_cdr(&b).unwrap(), q);
}

#[test]
fn time_conversions() {
    assert_eq!(
        Time::from_nanos(-1),
        Time {
            sec: -1,
            nanosec: 999_999_999
        }
    );
    assert_eq!(Time::from_nanos(1_500_000_000).to_nanos(), 1_500_000_000);
    assert_eq!(
        Time {
            sec: -2,
            nanosec: 300_000_000
        }
        .to_nanos(),
        -1_700_000_000
    );
    assert_eq!(
        Time::from_nanos(i64::MAX),
        Time {
            sec: i32::MAX,
            nanosec: 999_999_999
        }
    );
}
