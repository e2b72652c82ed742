//! The object store of the distributed mode: checkpoints and outputs under one prefix,
//! through the `object_store` crate (a local directory or shared mount with `file://`,
//! S3 or an S3-compatible server with `s3://`).
//!
//! Every object a task writes is a deterministic function of the job's spec, so writes
//! are create-if-absent: a task redone after a lost lease writes nothing new, and a
//! duplicate that loses the race gets `AlreadyExists`, which is success here.

use std::sync::Arc;

use bytes::Bytes;
use object_store::aws::AmazonS3Builder;
use object_store::local::LocalFileSystem;
use object_store::path::Path as Key;
use object_store::prefix::PrefixStore;
use object_store::{ObjectStore, ObjectStoreExt as _, PutMode, PutOptions, PutPayload};

/// Why the store cannot be opened or used; the message names the URL or key.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// `--store-url` is not a `file://` or `s3://` URL.
    #[error("--store-url `{0}`: expected file:///absolute/path or s3://bucket[/prefix]")]
    BadUrl(String),
    /// The store refused or failed an operation.
    #[error("object store, key `{key}`: {source}")]
    Io {
        /// The key the operation was on.
        key: String,
        /// What the store said.
        source: object_store::Error,
    },
    /// The object does not exist.
    #[error("object store: no object `{0}`")]
    Missing(String),
}

/// A handle on the store (cheap to clone).
#[derive(Clone)]
pub struct Store {
    inner: Arc<dyn ObjectStore>,
    url: String,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store").field("url", &self.url).finish()
    }
}

impl Store {
    /// Opens `url`: `file:///dir` (created if missing) or `s3://bucket[/prefix]`, with
    /// the S3 settings from the usual `AWS_*` variables (`AWS_ENDPOINT_URL` for an
    /// S3-compatible server, `AWS_ALLOW_HTTP=true` for one without TLS).
    pub fn open(url: &str) -> Result<Store, StoreError> {
        let bad = || StoreError::BadUrl(url.to_owned());
        let inner: Arc<dyn ObjectStore> = if let Some(path) = url.strip_prefix("file://") {
            if !path.starts_with('/') {
                return Err(bad());
            }
            std::fs::create_dir_all(path).map_err(|e| StoreError::Io {
                key: path.to_owned(),
                source: object_store::Error::Generic {
                    store: "LocalFileSystem",
                    source: Box::new(e),
                },
            })?;
            let fs = LocalFileSystem::new_with_prefix(path).map_err(|source| StoreError::Io {
                key: path.to_owned(),
                source,
            })?;
            Arc::new(fs.with_automatic_cleanup(true))
        } else if let Some(rest) = url.strip_prefix("s3://") {
            let (bucket, prefix) = rest.split_once('/').unwrap_or((rest, ""));
            if bucket.is_empty() {
                return Err(bad());
            }
            let s3 = AmazonS3Builder::from_env()
                .with_bucket_name(bucket)
                .build()
                .map_err(|source| StoreError::Io {
                    key: url.to_owned(),
                    source,
                })?;
            let prefix = prefix.trim_matches('/');
            if prefix.is_empty() {
                Arc::new(s3)
            } else {
                Arc::new(PrefixStore::new(s3, prefix))
            }
        } else {
            return Err(bad());
        };
        Ok(Store {
            inner,
            url: url.to_owned(),
        })
    }

    /// The URL it was opened with.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Writes `bytes` at `key` unless an object is already there (then it is left as it
    /// is: every writer of a key writes the same bytes). Returns whether this call wrote.
    pub async fn put_new(&self, key: &str, bytes: Vec<u8>) -> Result<bool, StoreError> {
        let opts = PutOptions {
            mode: PutMode::Create,
            ..PutOptions::default()
        };
        match self
            .inner
            .put_opts(&Key::from(key), PutPayload::from(bytes), opts)
            .await
        {
            Ok(_) => Ok(true),
            Err(object_store::Error::AlreadyExists { .. }) => Ok(false),
            Err(source) => Err(StoreError::Io {
                key: key.to_owned(),
                source,
            }),
        }
    }

    /// The object at `key`.
    pub async fn get(&self, key: &str) -> Result<Bytes, StoreError> {
        let res = self.inner.get(&Key::from(key)).await;
        match res {
            Ok(r) => r.bytes().await.map_err(|source| StoreError::Io {
                key: key.to_owned(),
                source,
            }),
            Err(object_store::Error::NotFound { .. }) => Err(StoreError::Missing(key.to_owned())),
            Err(source) => Err(StoreError::Io {
                key: key.to_owned(),
                source,
            }),
        }
    }

    /// The size of the object at `key`, bytes, or `None` if there is none.
    pub async fn size(&self, key: &str) -> Result<Option<u64>, StoreError> {
        match self.inner.head(&Key::from(key)).await {
            Ok(meta) => Ok(Some(meta.size)),
            Err(object_store::Error::NotFound { .. }) => Ok(None),
            Err(source) => Err(StoreError::Io {
                key: key.to_owned(),
                source,
            }),
        }
    }

    /// Deletes every object under `prefix` (missing ones are not an error).
    pub async fn delete_prefix(&self, prefix: &str) -> Result<(), StoreError> {
        use futures_util::TryStreamExt as _;
        let key = Key::from(prefix);
        let listed: Vec<_> = self
            .inner
            .list(Some(&key))
            .try_collect()
            .await
            .map_err(|source| StoreError::Io {
                key: prefix.to_owned(),
                source,
            })?;
        for meta in listed {
            match self.inner.delete(&meta.location).await {
                Ok(()) | Err(object_store::Error::NotFound { .. }) => {}
                Err(source) => {
                    return Err(StoreError::Io {
                        key: meta.location.to_string(),
                        source,
                    });
                }
            }
        }
        Ok(())
    }
}

/// A streamed object: its size, bytes, and its bytes as they arrive.
pub struct Streamed {
    /// Size, bytes.
    pub size: u64,
    /// The body.
    pub body: futures_util::stream::BoxStream<'static, object_store::Result<Bytes>>,
}

impl Store {
    /// The object at `key` as a stream (downloads of frames and archives are not held in
    /// memory).
    pub async fn stream(&self, key: &str) -> Result<Streamed, StoreError> {
        match self.inner.get(&Key::from(key)).await {
            Ok(r) => Ok(Streamed {
                size: r.meta.size,
                body: r.into_stream(),
            }),
            Err(object_store::Error::NotFound { .. }) => Err(StoreError::Missing(key.to_owned())),
            Err(source) => Err(StoreError::Io {
                key: key.to_owned(),
                source,
            }),
        }
    }

    /// Writes `bytes` at `key`, replacing any object there (for objects too large for
    /// one create-if-absent put, whose every writer writes the same bytes).
    pub async fn put_large(
        &self,
        key: &str,
        mut read: impl std::io::Read + Send,
    ) -> Result<u64, StoreError> {
        use tokio::io::AsyncWriteExt as _;
        let io = |e: std::io::Error| StoreError::Io {
            key: key.to_owned(),
            source: object_store::Error::Generic {
                store: "upload",
                source: Box::new(e),
            },
        };
        let mut w = object_store::buffered::BufWriter::new(self.inner.clone(), Key::from(key));
        let mut buf = vec![0u8; 1 << 20];
        let mut total = 0u64;
        loop {
            let n = read.read(&mut buf).map_err(io)?;
            if n == 0 {
                break;
            }
            w.write_all(&buf[..n]).await.map_err(io)?;
            total += n as u64;
        }
        w.shutdown().await.map_err(io)?;
        Ok(total)
    }
}
