//! `GET /v1/jobs/{id}/progress`: a WebSocket of a job's record (as `GET /v1/jobs/{id}`
//! answers it, without the task list), sent as a text message whenever it changes and
//! closed with 1000 once the job has ended. Either backend.

use std::time::Duration;

use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade, close_code};
use axum::extract::{Path, State};
use axum::response::Response;
use futures_util::SinkExt;
use serde_json::Value;
use tokio::time::Instant;

use super::AppState;
use super::error::ApiError;
use super::owner::Owner;
use super::ws_guard::{Budget, PING_AFTER, READ_TIMEOUT, close_for, flushed, stream_permit};

/// How often the record is read for changes.
pub const POLL: Duration = Duration::from_millis(250);

/// The record now, and whether the job has ended.
async fn record(state: &AppState, id: &str, owner: &Owner) -> Result<(Value, bool), ApiError> {
    let value = if let Some(farm) = &state.farm {
        serde_json::to_value(farm.record(id, owner, false).await?)
    } else {
        serde_json::to_value(state.jobs.get(id, owner)?.record())
    }
    .map_err(|e| ApiError::Internal(e.to_string()))?;
    let ended = !matches!(value["state"].as_str(), Some("queued" | "running"));
    Ok((value, ended))
}

/// The upgrade: 404 for a job the caller does not see, 429 past `max_streams`.
pub async fn upgrade(
    State(state): State<AppState>,
    Path(id): Path<String>,
    owner: Owner,
    ws: WebSocketUpgrade,
) -> Result<Response, ApiError> {
    record(&state, &id, &owner).await?;
    let permit = stream_permit(&state)?;
    Ok(ws
        .max_message_size(64 << 10)
        .on_upgrade(move |socket| async move {
            let _permit = permit;
            state.metrics.streams_open.add(1);
            serve(socket, &state, &id, &owner).await;
            state.metrics.streams_open.sub(1);
        }))
}

async fn serve(mut socket: WebSocket, state: &AppState, id: &str, owner: &Owner) {
    let mut shutdown = state.shutdown.clone();
    let mut last: Option<Value> = None;
    let mut budget = Budget::default();
    let (mut heard, mut pinged) = (Instant::now(), false);
    let mut next_poll = Instant::now();
    let close = loop {
        if Instant::now() >= next_poll {
            next_poll = Instant::now() + POLL;
            let (value, ended) = match record(state, id, owner).await {
                Ok(r) => r,
                Err(ApiError::NotFound(_)) => break Some((close_code::NORMAL, "job deleted")),
                Err(_) => break Some((close_code::AGAIN, "cannot read the job; try again")),
            };
            if last.as_ref() != Some(&value) {
                let text = value.to_string();
                if !flushed(socket.send(Message::Text(text.into()))).await {
                    break None;
                }
                last = Some(value);
            }
            if ended {
                break Some((close_code::NORMAL, "job ended"));
            }
        }
        let wake = next_poll.min(heard + if pinged { READ_TIMEOUT } else { PING_AFTER });
        tokio::select! {
            _ = shutdown.changed() => break Some((close_code::AWAY, "server shutting down")),
            _ = tokio::time::sleep_until(wake) => {
                if Instant::now() >= next_poll {
                    continue;
                }
                if pinged {
                    break None;
                }
                pinged = true;
                if !flushed(socket.send(Message::Ping(Default::default()))).await {
                    break None;
                }
            }
            msg = socket.recv() => {
                let msg = match msg {
                    Some(Ok(m)) => m,
                    Some(Err(e)) => match close_for(e) {
                        Some((code, _)) => break Some((code, "protocol error")),
                        None => break None,
                    },
                    None => break None,
                };
                if let Message::Close(_) = msg {
                    let _ = flushed(socket.flush()).await;
                    return;
                }
                (heard, pinged) = (Instant::now(), false);
                if !budget.spend() {
                    break Some((close_code::POLICY, "more messages than the stream's budget"));
                }
                // Owed pongs must leave before the next read (see `ws_guard`).
                if matches!(msg, Message::Ping(_)) && !flushed(socket.flush()).await {
                    break None;
                }
            }
        }
    };
    if let Some((code, reason)) = close {
        let frame = CloseFrame {
            code,
            reason: reason.into(),
        };
        let _ = flushed(socket.send(Message::Close(Some(frame)))).await;
    }
}
