//! Sessions beyond one node: a session's checkpoint in the store and its row in the
//! database (owner, the node that serves it, the latest checkpoint), so a new session can
//! start from it on any node and a restarted node restores its own.

use sqlx::Row;

use super::{Farm, db};
use crate::server::error::ApiError;
use crate::server::owner::Owner;

/// A saved session checkpoint.
#[derive(Debug, serde::Serialize)]
pub struct Saved {
    /// The session.
    pub session: String,
    /// The frame it holds.
    pub frame: u64,
    /// Its key in the store.
    pub checkpoint: String,
    /// Its size, bytes.
    pub bytes: u64,
}

/// A session a node serves, as its row says.
#[derive(Debug)]
pub struct NodeSession {
    /// Session id.
    pub id: String,
    /// Owner name.
    pub owner: String,
    /// Latest checkpoint's key.
    pub checkpoint: String,
}

fn store(e: super::store::StoreError) -> ApiError {
    ApiError::Internal(e.to_string())
}

impl Farm {
    /// Stores `bytes` as session `id`'s checkpoint of `frame` and makes it the latest.
    pub async fn save_session(
        &self,
        id: &str,
        owner: &str,
        node: &str,
        frame: u64,
        bytes: Vec<u8>,
    ) -> Result<Saved, ApiError> {
        let key = format!("sessions/{id}/{frame:06}.ckpt");
        let size = bytes.len() as u64;
        self.store.put_new(&key, bytes).await.map_err(store)?;
        sqlx::query(
            "INSERT INTO sessions (id, owner, node, frame, checkpoint) VALUES ($1, $2, $3, $4, $5) \
             ON CONFLICT (id) DO UPDATE SET node = $3, frame = $4, checkpoint = $5, \
                 saved_at = now()",
        )
        .bind(id)
        .bind(owner)
        .bind(node)
        .bind(frame as i64)
        .bind(&key)
        .execute(&self.pool)
        .await
        .map_err(db)?;
        Ok(Saved {
            session: id.to_owned(),
            frame,
            checkpoint: key,
            bytes: size,
        })
    }

    /// The latest checkpoint of session `id`, if `owner` sees it (404 otherwise).
    pub async fn session_checkpoint(&self, id: &str, owner: &Owner) -> Result<Vec<u8>, ApiError> {
        let row = sqlx::query("SELECT owner, checkpoint FROM sessions WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?
            .filter(|r| owner.sees(r.get::<&str, _>(0)))
            .ok_or_else(|| {
                ApiError::field(
                    "checkpoint",
                    format!("no checkpoint of session `{id}`: POST /v1/sessions/{id}/checkpoint makes one"),
                )
            })?;
        let key: String = row.get(1);
        Ok(self.store.get(&key).await.map_err(store)?.to_vec())
    }

    /// Session `id`'s owner, frame and latest checkpoint, if it has one and `owner` sees
    /// it.
    pub async fn adoptable(
        &self,
        id: &str,
        owner: &Owner,
    ) -> Result<Option<(String, u64, Vec<u8>)>, ApiError> {
        let row = sqlx::query("SELECT owner, frame, checkpoint FROM sessions WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?
            .filter(|r| owner.sees(r.get::<&str, _>(0)));
        let Some(row) = row else { return Ok(None) };
        let key: String = row.get(2);
        let bytes = self.store.get(&key).await.map_err(store)?.to_vec();
        Ok(Some((row.get(0), row.get::<i64, _>(1) as u64, bytes)))
    }

    /// Whether session `id` has a row `owner` sees.
    pub async fn has_session(&self, id: &str, owner: &Owner) -> Result<bool, ApiError> {
        let found: Option<String> = sqlx::query_scalar("SELECT owner FROM sessions WHERE id = $1")
            .bind(id)
            .fetch_optional(&self.pool)
            .await
            .map_err(db)?;
        Ok(found.is_some_and(|o| owner.sees(&o)))
    }

    /// Records that `node` serves session `id` now.
    pub async fn claim_session(&self, id: &str, node: &str) -> Result<(), ApiError> {
        sqlx::query("UPDATE sessions SET node = $2 WHERE id = $1")
            .bind(id)
            .bind(node)
            .execute(&self.pool)
            .await
            .map_err(db)?;
        Ok(())
    }

    /// The sessions `node` served when it last checkpointed them.
    pub async fn node_sessions(&self, node: &str) -> Result<Vec<NodeSession>, ApiError> {
        let rows = sqlx::query(
            "SELECT id, owner, checkpoint FROM sessions WHERE node = $1 ORDER BY saved_at",
        )
        .bind(node)
        .fetch_all(&self.pool)
        .await
        .map_err(db)?;
        Ok(rows
            .into_iter()
            .map(|r| NodeSession {
                id: r.get(0),
                owner: r.get(1),
                checkpoint: r.get(2),
            })
            .collect())
    }

    /// Forgets session `id`: its row and its checkpoints.
    pub async fn forget_session(&self, id: &str) -> Result<(), ApiError> {
        sqlx::query("DELETE FROM sessions WHERE id = $1")
            .bind(id)
            .execute(&self.pool)
            .await
            .map_err(db)?;
        self.store
            .delete_prefix(&format!("sessions/{id}/"))
            .await
            .map_err(store)
    }
}
