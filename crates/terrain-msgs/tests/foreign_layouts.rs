//! The C header and the Python ctypes module describe exactly the Rust layout:
//! a C program (compiled with the system C compiler) and a Python script print
//! sizes, alignments, every field's offset, size and type, and the shared
//! constants, and both outputs must equal what the Rust types say.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use terrain_msgs::{
    ATTRIBUTE_CLASS_NAMES, ATTRIBUTE_MODEL_ID, ESTIMATE_EVENT_SERVICE, ESTIMATE_SERVICE,
    FieldLayout, IMU_EVENT_SERVICE, IMU_SERVICE, ImuSample, MAX_CLASSES, MAX_WHEELS,
    NEW_DATA_EVENT_ID, STATUS_EVENT_SERVICE, STATUS_SERVICE, Status, TerrainEstimate,
    WHEEL_EVENT_SERVICE, WHEEL_SERVICE, WheelState,
};

struct Payload {
    rust: &'static str,
    c: &'static str,
    c_prefix: &'static str,
    size: usize,
    align: usize,
    type_name: &'static str,
    fields: &'static [FieldLayout],
    flags: &'static [(&'static str, u32)],
}

fn payloads() -> [Payload; 4] {
    [
        Payload {
            rust: "ImuSample",
            c: "TerrainImuSample",
            c_prefix: "TERRAIN_IMU_SAMPLE",
            size: size_of::<ImuSample>(),
            align: align_of::<ImuSample>(),
            type_name: ImuSample::TYPE_NAME,
            fields: ImuSample::FIELDS,
            flags: &[
                ("ACCEL_VALID", ImuSample::ACCEL_VALID),
                ("GYRO_VALID", ImuSample::GYRO_VALID),
            ],
        },
        Payload {
            rust: "TerrainEstimate",
            c: "TerrainEstimate",
            c_prefix: "TERRAIN_ESTIMATE",
            size: size_of::<TerrainEstimate>(),
            align: align_of::<TerrainEstimate>(),
            type_name: TerrainEstimate::TYPE_NAME,
            fields: TerrainEstimate::FIELDS,
            flags: &[
                ("MSPRT_SWITCHED", TerrainEstimate::MSPRT_SWITCHED),
                ("DEGRADED", TerrainEstimate::DEGRADED),
            ],
        },
        Payload {
            rust: "Status",
            c: "TerrainStatus",
            c_prefix: "TERRAIN_STATUS",
            size: size_of::<Status>(),
            align: align_of::<Status>(),
            type_name: Status::TYPE_NAME,
            fields: Status::FIELDS,
            flags: &[
                ("RECORDING", Status::RECORDING),
                ("DEGRADED", Status::DEGRADED),
            ],
        },
        Payload {
            rust: "WheelState",
            c: "TerrainWheelState",
            c_prefix: "TERRAIN_WHEEL_STATE",
            size: size_of::<WheelState>(),
            align: align_of::<WheelState>(),
            type_name: WheelState::TYPE_NAME,
            fields: WheelState::FIELDS,
            flags: &[
                ("VELOCITY_VALID", WheelState::VELOCITY_VALID),
                ("EFFORT_VALID", WheelState::EFFORT_VALID),
            ],
        },
    ]
}

/// (name in C, value) of the shared string and number constants.
fn constants() -> Vec<(&'static str, String)> {
    vec![
        ("IMU_SERVICE", IMU_SERVICE.to_string()),
        ("IMU_EVENT_SERVICE", IMU_EVENT_SERVICE.to_string()),
        ("ESTIMATE_SERVICE", ESTIMATE_SERVICE.to_string()),
        ("ESTIMATE_EVENT_SERVICE", ESTIMATE_EVENT_SERVICE.to_string()),
        ("STATUS_SERVICE", STATUS_SERVICE.to_string()),
        ("STATUS_EVENT_SERVICE", STATUS_EVENT_SERVICE.to_string()),
        ("WHEEL_SERVICE", WHEEL_SERVICE.to_string()),
        ("WHEEL_EVENT_SERVICE", WHEEL_EVENT_SERVICE.to_string()),
        ("NEW_DATA_EVENT_ID", NEW_DATA_EVENT_ID.to_string()),
        ("ATTRIBUTE_MODEL_ID", ATTRIBUTE_MODEL_ID.to_string()),
        ("ATTRIBUTE_CLASS_NAMES", ATTRIBUTE_CLASS_NAMES.to_string()),
        ("MAX_CLASSES", MAX_CLASSES.to_string()),
        ("MAX_WHEELS", MAX_WHEELS.to_string()),
    ]
}

/// The report both foreign programs must print, line for line.
fn expected_report() -> String {
    let mut out = String::new();
    for p in payloads() {
        writeln!(
            out,
            "struct {} {} {} {}",
            p.rust, p.size, p.align, p.type_name
        )
        .unwrap();
        for f in p.fields {
            writeln!(
                out,
                "field {} {} {} {} {}",
                p.rust,
                f.name,
                f.offset,
                f.ty.size(),
                f.ty
            )
            .unwrap();
        }
        for (flag, value) in p.flags {
            writeln!(out, "flag {} {} {}", p.rust, flag, value).unwrap();
        }
    }
    for (name, value) in constants() {
        writeln!(out, "const {name} {value}").unwrap();
    }
    out
}

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// C source printing the report through the header.
fn c_program() -> String {
    let mut src = String::from(
        "#include <stdalign.h>\n#include <stddef.h>\n#include <stdio.h>\n#include \"terrain_msgs.h\"\n\n",
    );
    // The exact declared type of a field, arrays included (& keeps them from decaying).
    src.push_str(
        "#define KIND(e) _Generic(&(e), uint32_t *: \"u32\", uint64_t *: \"u64\", double *: \"f64\", \
         double (*)[3]: \"f64[3]\", double (*)[4]: \"f64[4]\", double (*)[16]: \"f64[16]\", default: \"unknown\")\n\n",
    );
    src.push_str("int main(void) {\n");
    for p in payloads() {
        writeln!(
            src,
            "    {{ {c} v; (void)v; printf(\"struct {r} %zu %zu %s\\n\", sizeof({c}), alignof({c}), {pre}_TYPE_NAME);",
            c = p.c,
            r = p.rust,
            pre = p.c_prefix
        )
        .unwrap();
        for f in p.fields {
            // `class` is a C++ keyword; the header calls it `class_`.
            let c_name = if f.name == "class" { "class_" } else { f.name };
            writeln!(
                src,
                "      printf(\"field {r} {n} %zu %zu %s\\n\", offsetof({c}, {cn}), sizeof(v.{cn}), KIND(v.{cn}));",
                r = p.rust,
                n = f.name,
                c = p.c,
                cn = c_name
            )
            .unwrap();
        }
        for (flag, _) in p.flags {
            writeln!(
                src,
                "      printf(\"flag {r} {flag} %u\\n\", (unsigned){pre}_{flag});",
                r = p.rust,
                pre = p.c_prefix
            )
            .unwrap();
        }
        src.push_str("    }\n");
    }
    for (name, value) in constants() {
        let fmt = if value.parse::<u64>().is_ok() {
            "%d"
        } else {
            "%s"
        };
        writeln!(
            src,
            "    printf(\"const {name} {fmt}\\n\", TERRAIN_{name});"
        )
        .unwrap();
    }
    src.push_str("    return 0;\n}\n");
    src
}

#[test]
fn c_header_matches_rust_layout() {
    let dir = scratch_dir("c-header");
    let src = dir.join("layout.c");
    let exe = dir.join("layout");
    std::fs::write(&src, c_program()).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let status = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(crate_dir().join("include"))
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler `{cc}` (set CC): {e}"));
    assert!(status.success(), "compiling {} failed", src.display());
    let out = Command::new(&exe).output().unwrap();
    assert!(out.status.success());
    let report = String::from_utf8(out.stdout).unwrap();
    assert_eq!(report, expected_report());
}

#[test]
fn c_header_compiles_as_cpp() {
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".to_string());
    let dir = scratch_dir("cpp-header");
    let src = dir.join("layout.cpp");
    std::fs::write(
        &src,
        "#include \"terrain_msgs.h\"\nint main() { TerrainEstimate e{}; return (int)e.class_; }\n",
    )
    .unwrap();
    let status = Command::new(&cxx)
        .args([
            "-std=c++17",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-fsyntax-only",
            "-I",
        ])
        .arg(crate_dir().join("include"))
        .arg(&src)
        .status()
        .unwrap_or_else(|e| {
            panic!("cannot run the C++ compiler `{cxx}` (install g++ or set CXX): {e}")
        });
    assert!(status.success(), "terrain_msgs.h does not compile as C++");
}

const PYTHON_REPORT: &str = r#"
import ctypes, sys
import terrain_msgs as tm

def kind(t):
    if issubclass(t, ctypes.Array):
        return f"{kind(t._type_)}[{t._length_}]"
    if t._type_ == "d":
        return "f64"
    if t._type_ in "BHILQ":
        return f"u{8 * ctypes.sizeof(t)}"
    return "unknown"

for cls, flags in [
    (tm.ImuSample, ["ACCEL_VALID", "GYRO_VALID"]),
    (tm.TerrainEstimate, ["MSPRT_SWITCHED", "DEGRADED"]),
    (tm.Status, ["RECORDING", "DEGRADED"]),
    (tm.WheelState, ["VELOCITY_VALID", "EFFORT_VALID"]),
]:
    print(f"struct {cls.__name__} {ctypes.sizeof(cls)} {ctypes.alignment(cls)} {cls.type_name()}")
    for name, t in cls._fields_:
        print(f"field {cls.__name__} {name} {getattr(cls, name).offset} {ctypes.sizeof(t)} {kind(t)}")
    for flag in flags:
        print(f"flag {cls.__name__} {flag} {getattr(cls, flag)}")
for name in ["IMU_SERVICE", "IMU_EVENT_SERVICE", "ESTIMATE_SERVICE", "ESTIMATE_EVENT_SERVICE",
             "STATUS_SERVICE", "STATUS_EVENT_SERVICE", "WHEEL_SERVICE", "WHEEL_EVENT_SERVICE",
             "NEW_DATA_EVENT_ID", "ATTRIBUTE_MODEL_ID", "ATTRIBUTE_CLASS_NAMES", "MAX_CLASSES",
             "MAX_WHEELS"]:
    print(f"const {name} {getattr(tm, name)}")
"#;

#[test]
fn python_ctypes_module_matches_rust_layout() {
    let out = Command::new("python3")
        .arg("-B")
        .arg("-c")
        .arg(PYTHON_REPORT)
        .env("PYTHONPATH", crate_dir().join("python"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run python3: {e}"));
    assert!(
        out.status.success(),
        "python3 failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = String::from_utf8(out.stdout).unwrap();
    assert_eq!(report, expected_report());
}
