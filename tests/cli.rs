//! The `toonwater` binary: simulate, presets, mesh, and serve (start, answer, stop on SIGTERM).

use std::process::Command;

fn toonwater(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_toonwater"))
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("toonwater-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn simulate_prints_a_line_per_frame_and_a_table_and_writes_the_state() {
    let dir = temp_dir("simulate");
    let state = dir.join("state.json");
    let (ok, stdout, stderr) = toonwater(&[
        "simulate",
        "dam_break",
        "--frames",
        "3",
        "--out",
        state.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let frame_lines = stdout
        .lines()
        .filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
        .count();
    assert_eq!(frame_lines, 3, "{stdout}");
    for row in [
        "frames",
        "particles",
        "total substeps",
        "wall s",
        "particle-steps per s",
    ] {
        assert!(
            stdout.lines().any(|l| l.starts_with(row)),
            "no `{row}` row in\n{stdout}"
        );
    }
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&state).unwrap()).unwrap();
    assert_eq!(json["frame"], 3);
    assert_eq!(
        json["position"].as_array().unwrap().len(),
        json["particles"].as_u64().unwrap() as usize
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn simulate_writes_the_probes_of_a_scene_as_csv() {
    let dir = temp_dir("probes");
    let (scene, csv) = (dir.join("probed.json"), dir.join("probes.csv"));
    std::fs::write(
        &scene,
        r#"{"domain": {"min": [0, 0, 0], "max": [0.5, 0.1, 0.3]},
            "fluid": {"particle_spacing": 0.01, "kernel_ratio": 2.0, "stiffness": 200,
                      "clamp_pressure": true},
            "solver": {"max_substeps": 64},
            "blocks": [{"min": [0, 0, 0], "max": [0.1, 0.1, 0.2]}],
            "probes": [
              {"kind": "height", "name": "H", "position": [0.05, 0.05]},
              {"kind": "pressure", "name": "P", "position": [0.0, 0.05, 0.02],
               "normal": [1, 0, 0]},
              {"kind": "front", "name": "X", "direction": [1, 0, 0]}
            ]}"#,
    )
    .unwrap();
    let args = ["simulate", scene.to_str().unwrap(), "--frames", "4"];
    let (ok, stdout, stderr) =
        toonwater(&[&args[..], &["--probes-out", csv.to_str().unwrap()]].concat());
    assert!(ok, "{stderr}");
    assert!(stdout.contains("(4 samples)"), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time_s,H_m,P_Pa,X_m"));
    let rows: Vec<Vec<f64>> = lines
        .map(|line| line.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    // At t = 0 the column stands 0.2 m tall and its front is its far side, 0.1 m; the
    // fill lattice reads ρ0, so the wall sensor reads no pressure until the column weighs
    // on it (hydrostatic ≈ 1.8 kPa at 2 cm under 0.2 m).
    let first = &rows[0];
    assert_eq!(first[0], 0.0);
    assert!((first[1] - 0.2).abs() < 0.002, "{text}");
    assert!(first[2].abs() < 100.0, "{text}");
    assert!((first[3] - 0.1).abs() < 1e-4, "{text}");
    assert!(rows[1][2] > 500.0, "{text}");

    let (ok, _, stderr) = toonwater(&[
        "simulate",
        "dam_break",
        "--frames",
        "1",
        "--probes-out",
        csv.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("--probes-out") && stderr.contains("no probes"),
        "{stderr}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn simulate_names_the_bad_field_of_a_scene_file() {
    let dir = temp_dir("badscene");
    let path = dir.join("bad.json");
    std::fs::write(
        &path,
        r#"{"domain": {"min": [0,0,0], "max": [1,1,1]}, "solver": {"frame_dt": -1}}"#,
    )
    .unwrap();
    let (ok, _, stderr) = toonwater(&["simulate", path.to_str().unwrap(), "--frames", "1"]);
    assert!(!ok);
    assert!(stderr.contains("solver.frame_dt"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_unknown_preset_lists_the_known_ones() {
    let (ok, _, stderr) = toonwater(&["simulate", "tsunami", "--frames", "1"]);
    assert!(!ok);
    assert!(
        stderr.contains("dam_break") && stderr.contains("paper"),
        "{stderr}"
    );
}

#[test]
fn presets_list_and_print_json_that_parses_back() {
    let (ok, stdout, _) = toonwater(&["presets"]);
    assert!(ok);
    for name in ["dam_break", "drop", "fountain", "paper"] {
        assert!(stdout.contains(name), "{stdout}");
        let (ok, json, _) = toonwater(&["presets", name]);
        assert!(ok);
        toonwater_engine::scene::Scene::from_json(&json).unwrap();
    }
}

#[cfg(unix)]
#[test]
fn serve_answers_and_stops_gracefully_on_sigterm() {
    use std::io::{BufRead, BufReader, Read, Write};
    let dir = temp_dir("serve");
    let mut child = Command::new(env!("CARGO_BIN_EXE_toonwater"))
        .args(["serve", "--addr", "127.0.0.1:0"])
        .env("TOONWATER_DATA_DIR", dir.join("data"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("binary runs");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line.trim().rsplit("http://").next().unwrap().to_string();
    let mut conn = std::net::TcpStream::connect(&addr).expect("the server listens");
    conn.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .unwrap();
    let mut reply = String::new();
    conn.read_to_string(&mut reply).unwrap();
    assert!(reply.starts_with("HTTP/1.1 200"), "{reply}");
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert!(status.success(), "exits 0 after SIGTERM: {status}");
}

#[test]
fn mesh_writes_a_glb_that_reads_back_with_the_printed_counts() {
    let dir = temp_dir("mesh");
    let out = dir.join("drop.glb");
    let (ok, stdout, stderr) = toonwater(&[
        "mesh",
        "drop",
        "--frame",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let printed = |row: &str| -> usize {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("no {row} in {stdout}"));
        line.split_whitespace().last().unwrap().parse().unwrap()
    };
    let file =
        gltf::Gltf::from_slice(&std::fs::read(&out).unwrap()).expect("the gltf crate reads it");
    let prim = file.meshes().next().unwrap().primitives().next().unwrap();
    let positions = prim.get(&gltf::Semantic::Positions).unwrap();
    assert_eq!(positions.count(), printed("vertices"));
    assert_eq!(prim.indices().unwrap().count(), 3 * printed("triangles"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn mesh_refuses_a_bad_cell_size_clearly() {
    let dir = temp_dir("meshbad");
    let out = dir.join("x.glb");
    let (ok, _, stderr) = toonwater(&[
        "mesh",
        "drop",
        "--cell-size=-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("cell_size"), "{stderr}");
    assert!(!out.exists());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn render_writes_numbered_pngs_that_decode_and_refuses_bad_sizes() {
    let dir = temp_dir("render");
    let (ok, stdout, stderr) = toonwater(&[
        "render",
        "drop",
        "--frames",
        "3..=4",
        "--width",
        "160",
        "--height",
        "96",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("render ms/frame"), "{stdout}");
    for frame in [3, 4] {
        let img = image::open(dir.join(format!("frame_{frame:05}.png"))).expect("PNG decodes");
        assert_eq!((img.width(), img.height()), (160, 96));
    }
    assert!(!dir.join("frame_00002.png").exists());
    let (ok, _, stderr) = toonwater(&[
        "render",
        "drop",
        "--width",
        "8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("width"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

/// Issue 12: a named view's size is set by `--width` and `--height`, so a bad size blames
/// that flag, not `--camera`; the message is the cause chain on one line.
#[test]
fn render_blames_the_width_flag_for_a_bad_width_issue_12() {
    let dir = temp_dir("render-width");
    let (ok, _, stderr) = toonwater(&[
        "render",
        "paper",
        "--width",
        "5000",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.starts_with("error: --width 5000: "), "{stderr}");
    assert!(!stderr.contains("--camera"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

/// Without `--camera` a frame takes the scene's own shot: a scene whose `camera.view` is
/// `top` renders as `--camera top` does, a scene with no shot as `--camera three_quarter`,
/// and a shot's `frame` brings the camera nearer than the whole tank's view.
#[test]
fn render_takes_the_scene_s_shot_without_a_camera_flag() {
    let dir = temp_dir("render-shot");
    let mut doc: serde_json::Value = serde_json::from_slice(
        &std::process::Command::new(env!("CARGO_BIN_EXE_toonwater"))
            .args(["presets", "drop"])
            .output()
            .expect("runs")
            .stdout,
    )
    .expect("preset JSON");
    let write = |name: &str, doc: &serde_json::Value| {
        let path = dir.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(&path, serde_json::to_vec(doc).unwrap()).unwrap();
        path
    };
    let render = |scene: &std::path::Path, camera: Option<&str>, out: &str| {
        let out = dir.join(out);
        let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
        let mut args = vec!["render", s, "--frames", "2..3", "--width", "160"];
        args.extend(["--height", "96", "--quiet", "--out", o]);
        if let Some(c) = camera {
            args.extend(["--camera", c]);
        }
        let (ok, _, stderr) = toonwater(&args);
        assert!(ok, "{stderr}");
        std::fs::read(out.join("frame_00002.png")).expect("frame written")
    };
    doc.as_object_mut().unwrap().remove("camera");
    let plain = write("plain.json", &doc);
    doc["camera"] = serde_json::json!({ "view": "top" });
    let top = write("top.json", &doc);
    let domain = doc["domain"].clone();
    let (lo, hi) = (&domain["min"], &domain["max"]);
    let mid: Vec<f64> = (0..3)
        .map(|k| 0.5 * (lo[k].as_f64().unwrap() + hi[k].as_f64().unwrap()))
        .collect();
    doc["camera"] = serde_json::json!({
        "view": "top",
        "frame": { "min": lo, "max": [mid[0], mid[1], hi[2]] }
    });
    let framed = write("framed.json", &doc);
    assert_eq!(
        render(&plain, None, "a"),
        render(&plain, Some("three_quarter"), "b")
    );
    assert_eq!(render(&top, None, "c"), render(&top, Some("top"), "d"));
    assert_ne!(render(&top, None, "e"), render(&framed, None, "f"));
    std::fs::remove_dir_all(dir).ok();
}

/// A scene file that cannot be read is named once, with the reason once.
#[test]
fn a_missing_scene_file_is_named_with_its_reason_once() {
    let (ok, _, stderr) = toonwater(&["mesh", "no/such/scene.json", "--out", "x.glb"]);
    assert!(!ok);
    assert!(
        stderr.starts_with("error: scene no/such/scene.json: "),
        "{stderr}"
    );
    assert_eq!(stderr.matches("os error").count(), 1, "{stderr}");
}

/// Issue 13, "binding `0.0.0.0` says nothing": without tokens the server refuses to serve
/// off loopback, before binding anything, and says what to do.
#[test]
fn binding_0_0_0_0_without_tokens_is_refused_with_what_to_do() {
    let dir = temp_dir("exposed");
    let (ok, _, stderr) = toonwater(&[
        "serve",
        "--addr",
        "0.0.0.0:0",
        "--data-dir",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        stderr.contains("without tokens") && stderr.contains("--tokens FILE"),
        "{stderr}"
    );
    assert!(
        !dir.join("jobs").exists(),
        "it stopped before touching the data directory"
    );
}

#[test]
fn token_prints_a_line_for_the_file_and_the_token_apart() {
    let (ok, stdout, stderr) = toonwater(&["token", "alice", "--admin"]);
    assert!(ok, "{stderr}");
    let line = stdout.trim();
    let token = stderr.lines().last().unwrap().trim();
    assert_eq!(token.len(), 64, "{stderr}");
    assert!(!stdout.contains(token), "the file's line holds no secret");
    let store = toonwater::server::auth::TokenStore::parse(line).unwrap();
    let owner = store.verify(token).unwrap();
    assert!(owner.name() == "alice" && owner.is_admin());
    let (ok, _, stderr) = toonwater(&["token", "anonymous"]);
    assert!(!ok && stderr.contains("owner `anonymous`"), "{stderr}");
}

/// `--surface-kernel` picks the field's kernel by name on `mesh` and `render`: the two
/// kernels give different meshes and frames of the same scene, the default is anisotropic,
/// and an unknown name is refused by the flag's parser, listing the names it knows.
#[test]
fn surface_kernel_flag_picks_the_kernel_and_refuses_unknown_names() {
    let dir = temp_dir("kernel");
    let mesh = |kernel: Option<&str>, name: &str| {
        let out = dir.join(name);
        let mut args = vec![
            "mesh",
            "drop",
            "--frame",
            "5",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(k) = kernel {
            args.extend(["--surface-kernel", k]);
        }
        let (ok, stdout, stderr) = toonwater(&args);
        assert!(ok, "{stderr}");
        (stdout, std::fs::read(&out).unwrap())
    };
    let (iso_out, iso) = mesh(Some("isotropic"), "iso.glb");
    let (aniso_out, aniso) = mesh(Some("anisotropic"), "aniso.glb");
    let (default_out, default) = mesh(None, "default.glb");
    assert!(
        iso_out.contains("surface kernel         isotropic"),
        "{iso_out}"
    );
    assert!(
        aniso_out.contains("surface kernel         anisotropic"),
        "{aniso_out}"
    );
    assert!(default_out.contains("anisotropic"), "{default_out}");
    assert_ne!(iso, aniso, "the kernels give different meshes");
    assert_eq!(aniso, default, "anisotropic is the default");

    let (ok, _, stderr) = toonwater(&[
        "mesh",
        "drop",
        "--surface-kernel",
        "gaussian",
        "--out",
        dir.join("x.glb").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("--surface-kernel"), "{stderr}");
    assert!(
        stderr.contains("anisotropic") && stderr.contains("isotropic"),
        "{stderr}"
    );
    assert!(!dir.join("x.glb").exists());

    let render = |kernel: &str| {
        let out = dir.join(kernel);
        let (ok, _, stderr) = toonwater(&[
            "render",
            "drop",
            "--frames",
            "5..=5",
            "--width",
            "160",
            "--height",
            "96",
            "--quiet",
            "--surface-kernel",
            kernel,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{stderr}");
        image::open(out.join("frame_00005.png"))
            .expect("PNG decodes")
            .to_rgb8()
    };
    assert_ne!(render("isotropic"), render("anisotropic"));
    let (ok, _, stderr) = toonwater(&[
        "render",
        "drop",
        "--surface-kernel",
        "round",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(stderr.contains("--surface-kernel"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn validate_spheric2_writes_prefixes_names_its_walls_and_refuses_bad_flags() {
    let dir = temp_dir("validate");
    let out = dir.to_str().unwrap();
    let (ok, stdout, stderr) = toonwater(&[
        "validate",
        "spheric2",
        "--duration",
        "0.2",
        "--write-every",
        "0.1",
        "--walls",
        "mirror",
        "--out",
        out,
    ]);
    assert!(ok, "{stderr}");
    // One table for the 0.1 s prefix, one for the whole run; before the water reaches the
    // tank probes and the impact window, the table says so rather than "never" or NaN.
    assert_eq!(
        stdout
            .matches("SPHERIC test 2, dfsph draft, mirror walls:")
            .count(),
        2
    );
    assert!(stdout.contains("none in 100 ms"), "{stdout}");
    assert!(stdout.contains("P1 impact peak: not reached"), "{stdout}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    for ext in ["csv", "md", "png"] {
        let path = dir.join(format!("spheric2_dfsph_draft_mirror.{ext}"));
        assert!(path.is_file(), "{} missing", path.display());
        assert!(
            !dir.join(format!("spheric2_dfsph_draft_mirror.{ext}.part"))
                .exists()
        );
    }
    let csv = std::fs::read_to_string(dir.join("spheric2_dfsph_draft_mirror.csv")).unwrap();
    let last: f64 = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((last - 0.2).abs() < 0.011, "the CSV ends at {last} s");

    let (ok, _, stderr) = toonwater(&["validate", "spheric2", "--walls", "glass", "--out", out]);
    assert!(!ok && stderr.contains("--walls `glass`"), "{stderr}");
    let (ok, _, stderr) = toonwater(&[
        "validate",
        "spheric2",
        "--solver",
        "muller2003",
        "--walls",
        "mirror",
        "--out",
        out,
    ]);
    assert!(
        !ok && stderr.contains("--walls mirror: only with --solver dfsph"),
        "{stderr}"
    );
    let (ok, _, stderr) = toonwater(&["validate", "spheric2", "--write-every", "0", "--out", out]);
    assert!(!ok && stderr.contains("--write-every"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
