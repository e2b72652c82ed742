//! A fresh PostgreSQL database per test, on the server `TOONWATER_TEST_DATABASE_URL`
//! names (`.ci/postgres.sh` starts a throwaway one), dropped by the test.

use sqlx::Connection as _;
use toonwater::farm::{Farm, FarmConfig};

/// The server's URL, or a panic that says how to get one.
pub fn server_url() -> String {
    std::env::var("TOONWATER_TEST_DATABASE_URL").expect(
        "these tests need PostgreSQL: set TOONWATER_TEST_DATABASE_URL \
         (`.ci/postgres.sh` starts a throwaway cluster and prints its URL)",
    )
}

/// A database made for one test.
pub struct TestDb {
    /// Its URL.
    pub url: String,
    name: String,
}

impl TestDb {
    /// Creates an empty database.
    pub async fn new(tag: &str) -> TestDb {
        let server = server_url();
        let name = format!(
            "tw_{tag}_{}_{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .subsec_nanos()
        );
        let mut conn = sqlx::PgConnection::connect(&server).await.unwrap();
        sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE \"{name}\"")))
            .execute(&mut conn)
            .await
            .unwrap();
        let base = server.rsplit_once('/').map_or(server.as_str(), |(b, _)| b);
        TestDb {
            url: format!("{base}/{name}"),
            name,
        }
    }

    /// A farm on this database and a `file://` store in `dir`.
    pub async fn farm(&self, dir: &std::path::Path) -> Farm {
        Farm::connect(&self.config(dir)).await.unwrap().unwrap()
    }

    /// The flags for this database and a `file://` store in `dir`.
    pub fn config(&self, dir: &std::path::Path) -> FarmConfig {
        FarmConfig {
            database_url: Some(self.url.clone()),
            store_url: Some(format!("file://{}", dir.join("store").display())),
        }
    }

    /// Drops the database (every connection to it must be closed).
    pub async fn drop_db(self) {
        let mut conn = sqlx::PgConnection::connect(&server_url()).await.unwrap();
        let _ = sqlx::raw_sql(sqlx::AssertSqlSafe(format!(
            "DROP DATABASE IF EXISTS \"{}\" WITH (FORCE)",
            self.name
        )))
        .execute(&mut conn)
        .await;
    }
}
