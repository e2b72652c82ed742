//! Scenes as requests give them: a preset name (or `scaled_dam_break:N`, parsed by the
//! engine's `named_scene`) or a full scene, with optional overrides merged in, parsed with
//! the offending field named.

use serde_json::Value;

use super::error::ApiError;
use toonwater_engine::scene::{Scene, named_scene};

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
            let scene = named_scene(name).map_err(|e| ApiError::from_scene("preset", e))?;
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
