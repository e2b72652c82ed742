//! Scenes as requests give them: a preset name (or `scaled_dam_break:N`) or a full scene,
//! with optional overrides merged in, parsed with the offending field named.

use serde_json::Value;

use super::error::ApiError;
use toonwater_engine::scene::{Scene, preset, preset_names, scaled_dam_break};

/// Resolves a create (or job) body to a scene. `preset` names a built-in scene.
pub fn resolve_scene(
    preset_name: Option<&str>,
    scene: Option<&Value>,
    overrides: Option<&Value>,
) -> Result<(Scene, &'static str), ApiError> {
    let mut base = match (preset_name, scene) {
        (Some(_), Some(_)) => {
            return Err(ApiError::field(
                "scene",
                "give `preset` or `scene`, not both",
            ));
        }
        (None, None) => return Err(ApiError::field("preset", "give `preset` or `scene`")),
        (Some(name), None) => {
            let scene = preset(name).or_else(|| scaled(name)?).ok_or_else(|| {
                ApiError::field(
                    "preset",
                    format!(
                        "unknown preset `{name}`; known: {}, scaled_dam_break:N",
                        preset_names().join(", ")
                    ),
                )
            })?;
            serde_json::to_value(scene).map_err(|e| ApiError::Internal(e.to_string()))?
        }
        (None, Some(v)) => v.clone(),
    };
    let prefix = match (overrides, preset_name) {
        (Some(o), _) => {
            merge(&mut base, o);
            "overrides"
        }
        (None, Some(_)) => "preset",
        (None, None) => "scene",
    };
    let scene: Scene = {
        let bytes = serde_json::to_vec(&base).map_err(|e| ApiError::Internal(e.to_string()))?;
        Scene::from_json(std::str::from_utf8(&bytes).unwrap_or_default())
            .map_err(|e| ApiError::from_scene(prefix, e))?
    };
    Ok((scene, prefix))
}

/// `scaled_dam_break:N`, bounded so that the name alone cannot ask for a huge scene (the
/// particle limit is checked later, but the lattice is sized from N).
fn scaled(name: &str) -> Option<Option<Scene>> {
    let n = name.strip_prefix("scaled_dam_break:")?;
    Some(
        n.parse::<usize>()
            .ok()
            .filter(|n| (100..=10_000_000).contains(n))
            .map(scaled_dam_break),
    )
}

/// JSON merge patch (RFC 7386 without `null` deletes: a null replaces).
fn merge(base: &mut Value, patch: &Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                merge(b.entry(k.clone()).or_insert(Value::Null), v);
            }
        }
        (b, p) => *b = p.clone(),
    }
}
