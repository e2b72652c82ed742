openapi: 3.1.0
info:
  title: toonwater
  version: 0.1.0
  summary: SPH water simulation sessions, marching-cubes meshes and cartoon frames.
  description: |
    Sessions own fixed-step SPH simulations. Step them, or run them, and ask for their
    particles, their surface as binary glTF, or cartoon frames; stream meshes over a
    WebSocket; run scripted jobs that write frames into the server's data directory.

    Units are SI and z is up (glTF output is y-up). Every error is
    `{"error": {"code", "message", "field"?, "limit"?, "request_id"?}}`: `field` names the
    offending body field (JSON path) or query parameter, `limit` the configured limit that
    was passed, `request_id` the id every response also carries in its `x-request-id`
    header. A server error (5xx) says only "internal error" and its request id; the
    server's log has the detail under that id.
    Limits are server flags (`toonwater serve --help`); defaults: 32 sessions, 200,000
    particles per session, 1,000,000 in total, 16 M neighbour-grid cells, 4,194,304 image
    pixels, 1,000 frames per step, 2,000 frames per job, 8 active jobs, 64 streams, 1 MiB
    bodies, 60 s per request.
    Resource bounds (also flags): 256 MiB of cached outputs over all sessions, 64 MiB per
    mesh or frame (`max_output_bytes`, estimated before computing), 1,000,000,000
    particle-substeps per step at worst (`max_step_work`), 512 connections
    (`max_connections`), 64 requests waiting for compute (`max_compute_queue`), 10 s to
    send headers (also the keep-alive idle timeout); responses over 1 MiB go uncompressed.
    A saturated server answers 503 with `Retry-After`.
servers:
  - url: http://127.0.0.1:8080
# A bearer token where the server has a token file (always off loopback); none on a
# loopback server without one.
security:
  - bearer: []
  - {}
paths:
  /:
    get:
      operationId: viewer
      security: []
      summary: The browser viewer (clients/web/index.html), a self-contained page.
      responses:
        "200":
          description: The viewer page.
          content:
            text/html:
              schema:
                type: string
  /healthz:
    get:
      operationId: healthz
      security: []
      summary: Liveness.
      responses:
        "200":
          description: The server is up.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status: { type: string, const: ok }
  /metrics:
    get:
      operationId: metrics
      summary: Counters and gauges in the Prometheus text format.
      responses:
        "200":
          description: Prometheus text exposition (version 0.0.4).
          content:
            text/plain:
              schema: { type: string }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403": { $ref: "#/components/responses/Forbidden" }
  /v1/presets:
    get:
      operationId: listPresets
      summary: The built-in scenes.
      responses:
        "200":
          description: Every preset's name and what it shows.
          content:
            application/json:
              schema:
                type: object
                required: [presets]
                properties:
                  presets:
                    type: array
                    items:
                      type: object
                      required: [name, summary]
                      properties:
                        name: { type: string }
                        summary: { type: string }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/presets/{name}:
    get:
      operationId: showPreset
      summary: A preset's scene JSON, to copy and edit.
      parameters:
        - name: name
          in: path
          required: true
          description: Preset name.
          schema: { type: string }
      responses:
        "200":
          description: The scene.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Scene" }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/sessions:
    post:
      operationId: createSession
      summary: Create a session from a preset (with overrides) or a full scene.
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: "#/components/schemas/CreateSession" }
            examples:
              preset: { summary: A built-in scene, value: { preset: drop } }
      responses:
        "201":
          description: Created; `Location` is the session's URL.
          headers:
            Location:
              description: Path of the new session.
              schema: { type: string }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionStatus" }
          links:
            showSession:
              operationId: showSession
              parameters: { id: "$response.body#/id" }
            stepSession:
              operationId: stepSession
              parameters: { id: "$response.body#/id" }
            runSession:
              operationId: runSession
              parameters: { id: "$response.body#/id" }
            pauseSession:
              operationId: pauseSession
              parameters: { id: "$response.body#/id" }
            sessionParticles:
              operationId: sessionParticles
              parameters: { id: "$response.body#/id" }
            sessionMesh:
              operationId: sessionMesh
              parameters: { id: "$response.body#/id" }
            sessionFrame:
              operationId: sessionFrame
              parameters: { id: "$response.body#/id" }
            sessionProbes:
              operationId: sessionProbes
              parameters: { id: "$response.body#/id" }
            checkpointSession:
              operationId: checkpointSession
              parameters: { id: "$response.body#/id" }
            deleteSession:
              operationId: deleteSession
              parameters: { id: "$response.body#/id" }
        "400": { $ref: "#/components/responses/InvalidJson" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "422": { $ref: "#/components/responses/Invalid" }
        "429": { $ref: "#/components/responses/TooMany" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "503": { $ref: "#/components/responses/Unavailable" }
    get:
      operationId: listSessions
      summary: The caller's live sessions (an admin's, everyone's).
      responses:
        "200":
          description: Statuses, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions:
                    type: array
                    items: { $ref: "#/components/schemas/SessionStatus" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/sessions/{id}:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: showSession
      summary: Status as of the last completed frame; answers at once while the session computes.
      responses:
        "200":
          description: The status.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionStatus" }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
    delete:
      operationId: deleteSession
      summary: Remove a session; its streams close with 1001.
      responses:
        "204": { description: Removed. }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/sessions/{id}/step:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    post:
      operationId: stepSession
      summary: Advance a paused session by whole frames; the body is optional (one frame).
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                frames:
                  type: integer
                  minimum: 1
                  default: 1
                  description: Frames to advance, at most `max_frames_per_step`.
      responses:
        "200":
          description: The status after the last frame.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionStatus" }
        "400": { $ref: "#/components/responses/InvalidJson" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { $ref: "#/components/responses/Conflict" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "422": { $ref: "#/components/responses/Invalid" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "429": { $ref: "#/components/responses/TooMany" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /v1/sessions/{id}/run:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    post:
      operationId: runSession
      summary: Step continuously until paused; the body is optional (real time).
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                mode:
                  type: string
                  enum: [realtime, fast]
                  default: realtime
                  description: "`realtime`: one frame per frame_dt of wall time; `fast`: frames back to back."
      responses:
        "200":
          description: The status, now running.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionStatus" }
        "400": { $ref: "#/components/responses/InvalidJson" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { $ref: "#/components/responses/Conflict" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "422": { $ref: "#/components/responses/Invalid" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "429": { $ref: "#/components/responses/TooMany" }
  /v1/sessions/{id}/pause:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    post:
      operationId: pauseSession
      summary: Stop running after the current frame (a body, if any, is ignored).
      responses:
        "200":
          description: The status, paused.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/SessionStatus" }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
  /v1/sessions/{id}/checkpoint:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    post:
      operationId: checkpointSession
      summary: Store the current frame's full state as the session's latest checkpoint (distributed mode).
      description: >-
        The checkpoint goes to the object store and becomes the session's latest: when this
        node (`--node-name`) starts again it restores the session under its id at that
        frame, and `POST /v1/sessions` with `{"checkpoint": ID}` starts a new session from
        it on any node. Stepping on from a checkpoint gives the same bytes as never
        stopping. 409 on a server without `--database-url` and `--store-url`. No body.
      responses:
        "201":
          description: Stored.
          content:
            application/json:
              schema:
                type: object
                required: [session, frame, checkpoint, bytes]
                properties:
                  session: { type: string }
                  frame: { type: integer }
                  checkpoint: { type: string, description: Its key in the store. }
                  bytes: { type: integer }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { $ref: "#/components/responses/Conflict" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
  /v1/sessions/{id}/particles:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: sessionParticles
      summary: The current frame's particles, as JSON or (with `Accept application/octet-stream`) binary.
      parameters:
        - name: Accept
          in: header
          required: false
          description: "`application/octet-stream` for the binary layout; JSON otherwise."
          schema: { type: string }
      responses:
        "200":
          description: |
            JSON: one array per attribute. Binary, little-endian: a 16-byte header — magic
            `TWP1` (4 bytes), particle count (u32), frame (u64) — then one 32-byte record per
            particle: position x, y, z (f32, m), velocity x, y, z (f32, m/s), density (f32,
            kg/m³), id (u32). z is up.
          headers:
            X-Frame:
              description: Frame the particles are of.
              schema: { type: integer }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Particles" }
            application/octet-stream:
              schema: { type: string, contentMediaType: application/octet-stream }
        "404": { $ref: "#/components/responses/NotFound" }
        "406": { $ref: "#/components/responses/NotAcceptable" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /v1/sessions/{id}/mesh.glb:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: sessionMesh
      summary: The current frame's marching-cubes surface as binary glTF (y-up, metres), cached per frame and parameters.
      parameters:
        - $ref: "#/components/parameters/CellSize"
        - $ref: "#/components/parameters/KernelRadius"
        - $ref: "#/components/parameters/IsoLevel"
        - $ref: "#/components/parameters/SmoothingIterations"
        - $ref: "#/components/parameters/MinParticleField"
        - $ref: "#/components/parameters/Kernel"
        - $ref: "#/components/parameters/Speed"
      responses:
        "200":
          description: A glTF 2.0 binary with one triangle mesh (positions, normals, and `_SPEED` per vertex unless `speed=false`).
          headers:
            X-Frame:
              description: Frame the mesh is of.
              schema: { type: integer }
          content:
            model/gltf-binary:
              schema: { type: string, contentMediaType: model/gltf-binary }
        "404": { $ref: "#/components/responses/NotFound" }
        "422": { $ref: "#/components/responses/Invalid" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /v1/sessions/{id}/frame.png:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: sessionFrame
      summary: The current frame drawn as cartoon water.
      parameters:
        - $ref: "#/components/parameters/Width"
        - $ref: "#/components/parameters/Height"
        - $ref: "#/components/parameters/Camera"
        - $ref: "#/components/parameters/Style"
        - $ref: "#/components/parameters/Kernel"
      responses:
        "200":
          description: An RGB PNG.
          content:
            image/png:
              schema: { type: string, contentMediaType: image/png }
        "404": { $ref: "#/components/responses/NotFound" }
        "422": { $ref: "#/components/responses/Invalid" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /v1/sessions/{id}/probes:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: sessionProbes
      summary: The samples of the scene's probes over the frames completed so far, as JSON or CSV.
      description: |
        Every sample since the session started, the newest 200,000 (older ones are dropped
        by halves and counted in `dropped`). A scene samples its probes at the start of
        every frame, or every `probe_every_substeps` substeps. Answers at once, even while
        the session computes. See docs/scenes.md, "Probes".
      parameters:
        - name: format
          in: query
          required: false
          description: "`json` or `csv`; absent: from `Accept` (JSON unless it asks for `text/csv`)."
          schema: { type: string, enum: [json, csv] }
        - name: Accept
          in: header
          required: false
          description: "`text/csv` for CSV; JSON otherwise."
          schema: { type: string }
      responses:
        "200":
          description: |
            JSON: the probes (name, kind, unit), the sample times (s) and one row of values
            per time, in the probes' order (null: no value, e.g. a front with no fluid).
            CSV: a header `time_s,NAME_UNIT,…` (e.g. `H1_m`, `P1_Pa`), then one line per
            sample; an empty field is no value.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/ProbeSeries" }
            text/csv:
              schema: { type: string }
        "404":
          description: No such session, or its scene has no probes.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Error" }
        "406": { $ref: "#/components/responses/NotAcceptable" }
        "422": { $ref: "#/components/responses/Invalid" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooMany" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /v1/sessions/{id}/stream:
    parameters:
      - $ref: "#/components/parameters/SessionId"
    get:
      operationId: sessionStream
      summary: WebSocket of meshes, particles or frames as the session runs.
      description: |
        Upgrade with the usual WebSocket handshake. A browser, which cannot set
        `Authorization` on a WebSocket, may offer the subprotocols `toonwater` and
        `toonwater.bearer.TOKEN` instead; the server then answers `toonwater`. The client gets the current frame at
        once, then a message whenever the session is `every` frames past the last one sent.
        A slow client skips frames: nothing is queued. Every message is binary: a 32-byte
        little-endian header — magic `TWS1` (4 bytes), kind (u8: 1 particles, 2 mesh,
        3 frame), 3 reserved bytes, frame (u64), simulated time (f64, s), payload length
        (u32), 4 reserved bytes — then the payload: the binary particle layout of
        `/particles`, a `.glb`, or a PNG. The server closes with 1001 when the session is
        deleted or the server stops, 1011 if the output cannot be made, 1013 when the
        compute queue is full, and echoes a client's close frame. A broken frame closes
        with 1002, text that is not UTF-8 with 1007, a message past 64 KiB with 1009, and
        more than 64 messages at once or 8 per second after (pings included) with 1008. A
        client that does not read for 10 s or is silent for 75 s is dropped.
      parameters:
        - name: kind
          in: query
          required: false
          description: What to stream.
          schema: { type: string, enum: [mesh, particles, frame], default: mesh }
        - name: every
          in: query
          required: false
          description: At most one message per this many frames.
          schema: { type: integer, minimum: 1, maximum: 1000, default: 1 }
        - $ref: "#/components/parameters/CellSize"
        - $ref: "#/components/parameters/KernelRadius"
        - $ref: "#/components/parameters/IsoLevel"
        - $ref: "#/components/parameters/SmoothingIterations"
        - $ref: "#/components/parameters/MinParticleField"
        - $ref: "#/components/parameters/Kernel"
        - $ref: "#/components/parameters/Speed"
        - $ref: "#/components/parameters/Width"
        - $ref: "#/components/parameters/Height"
        - $ref: "#/components/parameters/Camera"
        - $ref: "#/components/parameters/Style"
      responses:
        "101": { description: Switching to the WebSocket protocol. }
        "400":
          description: Not a WebSocket upgrade request.
        "404": { $ref: "#/components/responses/NotFound" }
        "422": { $ref: "#/components/responses/Invalid" }
        "426":
          description: The request did not ask to upgrade.
        "429": { $ref: "#/components/responses/TooMany" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs:
    post:
      operationId: createJob
      summary: Queue a scripted job that simulates a scene and writes its frames.
      description: >-
        In the distributed mode (`--database-url`, `--store-url`) the job is stored as
        tasks (simulation segments, one render per written frame, the archive) that
        `toonwater worker` processes run; an `Idempotency-Key` makes a retried request
        safe.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: >-
            Distributed mode only (422 otherwise). The same key and the same body return
            the job the first request made (with `Idempotent-Replayed: true`); the same key
            with another body is 409. 1 to 255 ASCII characters, per owner.
          schema: { type: string, minLength: 1, maxLength: 255 }
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: "#/components/schemas/JobSpec" }
            examples:
              preset: { summary: Two frames of a built-in scene, value: { preset: drop, frames: 2 } }
      responses:
        "202":
          description: Accepted; `Location` is the job's URL.
          headers:
            Location:
              description: Path of the new job.
              schema: { type: string }
            Idempotent-Replayed:
              description: "`true` when an earlier request with this `Idempotency-Key` made the job."
              schema: { type: string, enum: ["true"] }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
          links:
            showJob:
              operationId: showJob
              parameters: { id: "$response.body#/id" }
            jobArchive:
              operationId: jobArchive
              parameters: { id: "$response.body#/id" }
            resumeJob:
              operationId: resumeJob
              parameters: { id: "$response.body#/id" }
            deleteJob:
              operationId: deleteJob
              parameters: { id: "$response.body#/id" }
        "400": { $ref: "#/components/responses/InvalidJson" }
        "413": { $ref: "#/components/responses/TooLarge" }
        "415": { $ref: "#/components/responses/UnsupportedMediaType" }
        "409": { $ref: "#/components/responses/Conflict" }
        "422": { $ref: "#/components/responses/Invalid" }
        "429": { $ref: "#/components/responses/TooMany" }
        "401": { $ref: "#/components/responses/Unauthorized" }
    get:
      operationId: listJobs
      summary: The caller's jobs (an admin's, everyone's), finished ones from earlier runs of the server included.
      responses:
        "200":
          description: Jobs, oldest first.
          content:
            application/json:
              schema:
                type: object
                required: [jobs]
                properties:
                  jobs:
                    type: array
                    items: { $ref: "#/components/schemas/Job" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: showJob
      summary: State and progress.
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
    delete:
      operationId: deleteJob
      summary: Cancel an active job, or remove a finished one with its files.
      responses:
        "200":
          description: Cancelled; it stops after its current frame and keeps what it wrote.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "204": { description: Removed with its files. }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs/{id}/resume:
    parameters:
      - $ref: "#/components/parameters/JobId"
    post:
      operationId: resumeJob
      summary: Run an interrupted, cancelled, failed or corrupt job on from its last written frame.
      description: >-
        The simulation is deterministic, so the job re-simulates the frames it already
        wrote, without writing them again, and goes on from there: the files are the bytes an
        uninterrupted run writes. No body.
      responses:
        "202":
          description: Queued again; poll the job for progress.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { $ref: "#/components/responses/Conflict" }
        "429": { $ref: "#/components/responses/TooMany" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs/{id}/archive.tar:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: jobArchive
      summary: Every file the job wrote and a `manifest.json`, as one tar, once it is done.
      description: >-
        The files in frame order, then `manifest.json` (`format`, the job's `spec`, and each
        file's `name`, `bytes` and `sha256`). Headers are fixed (mode 0644, owner 0, time
        0), so the same spec gives the same bytes on either backend and any machine.
      responses:
        "200":
          description: A POSIX tar archive.
          content:
            application/x-tar:
              schema: { type: string, contentMediaType: application/x-tar }
        "404": { $ref: "#/components/responses/NotFound" }
        "409": { $ref: "#/components/responses/Conflict" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs/{id}/files/{name}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: name
        in: path
        required: true
        description: A name from the job's `files`, e.g. `frame_000010.glb`, or `probes.csv` (written after the last frame when the scene has probes).
        schema: { type: string }
    get:
      operationId: jobFile
      summary: One written frame file.
      responses:
        "200":
          description: The file.
          content:
            model/gltf-binary:
              schema: { type: string, contentMediaType: model/gltf-binary }
            image/png:
              schema: { type: string, contentMediaType: image/png }
            text/csv:
              schema: { type: string }
        "404": { $ref: "#/components/responses/NotFound" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/jobs/{id}/progress:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: jobProgress
      summary: A WebSocket of the job's record, sent as text whenever it changes; closed with 1000 once the job has ended.
      description: >-
        Each message is the record `GET /v1/jobs/{id}` answers (without `tasks`). Closes
        with 1000 `job ended` after the last record, 1001 when the server shuts down, 1013
        when the record cannot be read. A plain GET without the upgrade is refused.
      responses:
        "101": { description: Switching to the WebSocket protocol. }
        "400":
          description: Not a WebSocket upgrade request.
        "404": { $ref: "#/components/responses/NotFound" }
        "426":
          description: The request did not ask to upgrade.
        "429": { $ref: "#/components/responses/TooMany" }
        "401": { $ref: "#/components/responses/Unauthorized" }
  /v1/workers:
    get:
      operationId: listWorkers
      summary: The distributed mode's workers, with heartbeat age, the task in hand and rate.
      description: >-
        An empty list with `mode: embedded` on a server that runs jobs itself. Only an admin
        (or the loopback operator) sees which job a worker's task belongs to.
      responses:
        "200":
          description: Every worker that registered, most recently started first.
          content:
            application/json:
              schema:
                type: object
                required: [mode, workers]
                properties:
                  mode: { type: string, enum: [embedded, distributed] }
                  workers:
                    type: array
                    items: { $ref: "#/components/schemas/Worker" }
        "401": { $ref: "#/components/responses/Unauthorized" }
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: "A token listed (as its SHA-256) in the server's `--tokens` file; `toonwater token NAME` makes one. Sessions and jobs belong to the token's owner: other owners get 404, listings show one's own, an admin token sees all. Optional on a loopback server without a token file."
  parameters:
    SessionId:
      name: id
      in: path
      required: true
      description: Session id, e.g. `s1`.
      schema: { type: string }
    JobId:
      name: id
      in: path
      required: true
      description: Job id.
      schema: { type: string }
    CellSize:
      name: cell_size
      in: query
      required: false
      description: Marching-cubes cell size, metres (default half the particle spacing).
      schema: { type: number, exclusiveMinimum: 0 }
    KernelRadius:
      name: kernel_radius
      in: query
      required: false
      description: Colour-field kernel radius, metres, 1 to 16 cell sizes (default twice the particle spacing).
      schema: { type: number, exclusiveMinimum: 0 }
    IsoLevel:
      name: iso_level
      in: query
      required: false
      description: Iso-level of the colour field, strictly between 0 and 1 (default 0.5).
      schema: { type: number, exclusiveMinimum: 0, exclusiveMaximum: 1 }
    SmoothingIterations:
      name: smoothing_iterations
      in: query
      required: false
      description: Taubin smoothing iterations (default 2).
      schema: { type: integer, minimum: 0, maximum: 100 }
    MinParticleField:
      name: min_particle_field
      in: query
      required: false
      description: Spray floor, 0 (off, default) or between iso_level and 1.
      schema: { type: number, minimum: 0, exclusiveMaximum: 1 }
    Kernel:
      name: kernel
      in: query
      required: false
      description: "The colour field's kernel: `anisotropic` (Yu & Turk 2013 ellipsoids shaped by each particle's neighbours, so flat water meshes flat; the default) or `isotropic` (round kernels, the reference). Another name is refused naming `kernel`."
      schema: { type: string, enum: [anisotropic, isotropic], default: anisotropic }
    Speed:
      name: speed
      in: query
      required: false
      description: Include the per-vertex `_SPEED` attribute (default true).
      schema: { type: boolean }
    Width:
      name: width
      in: query
      required: false
      description: Image width, pixels, 16 to 4096 (default 640); width × height at most `max_image_pixels`.
      schema: { type: integer, minimum: 16, maximum: 4096 }
    Height:
      name: height
      in: query
      required: false
      description: Image height, pixels, 16 to 4096 (default 360).
      schema: { type: integer, minimum: 16, maximum: 4096 }
    Camera:
      name: camera
      in: query
      required: false
      description: Named camera; absent, the scene's own shot (its `camera`; three_quarter where it has none).
      schema: { type: string, enum: [front, three_quarter, top] }
    Style:
      name: style
      in: query
      required: false
      description: 'Style as JSON text, e.g. `{"outline_px": 2}` URL-encoded: the renderer''s style fields (palette, bands, outlines, ripples, crests, foam); missing ones take the defaults, unknown ones are refused.'
      schema: { type: string }
  responses:
    Unauthorized:
      description: No bearer token, or one the server does not list (`unauthorized`).
      headers:
        WWW-Authenticate:
          description: '`Bearer realm="toonwater"`, with `error="invalid_token"` for a token that is not listed.'
          schema: { type: string }
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Forbidden:
      description: The token is not an admin's (`forbidden`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    InvalidJson:
      description: The body is not one JSON value, trailing data included (`invalid_json`), or the `Host` is not answered (`host_not_allowed`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Invalid:
      description: A field or parameter is unknown, of the wrong type or out of range (`invalid_field`, with `field`), a limit was passed (`limit_exceeded`, with `limit`), or the output cannot be made from this state (`unprocessable`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    NotFound:
      description: No such session, job, file, preset or route, or one another owner holds (`not_found`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Conflict:
      description: The resource's state does not allow it (`conflict`, or `simulation_failed` when the simulation blew up).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    TooLarge:
      description: The body is larger than `max_body_bytes` (`limit_exceeded`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    UnsupportedMediaType:
      description: The body is not declared `application/json`, in any case (`unsupported_media_type`); the message names the type given.
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    NotAcceptable:
      description: The `Accept` header allows neither JSON nor octet-stream (`not_acceptable`).
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    Unavailable:
      description: The server is saturated (`limit_exceeded`, `max_compute_queue` or `max_connections`); try again after `Retry-After` seconds.
      headers:
        Retry-After:
          description: Seconds to wait before trying again.
          schema: { type: integer }
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
    TooMany:
      description: A server-wide limit is reached (`limit_exceeded`, e.g. `max_sessions`, `max_total_particles`, `max_active_jobs`, `max_streams`), or the owner's quota (`owner_max_sessions`, `owner_max_particles`, `owner_max_active_jobs`, `owner_max_stored_bytes`) or rates (`owner_rate` in requests, `owner_cpu_rate` in compute seconds, with `Retry-After`).
      headers:
        Retry-After:
          description: Seconds until the owner's rate allows a request again (`owner_rate` and `owner_cpu_rate` only).
          schema: { type: integer, minimum: 1 }
      content:
        application/json:
          schema: { $ref: "#/components/schemas/Error" }
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code:
              type: string
              description: Machine-readable code.
              enum: [invalid_json, invalid_field, limit_exceeded, not_found, conflict, simulation_failed, unprocessable, unsupported_media_type, not_acceptable, method_not_allowed, bad_request, host_not_allowed, unauthorized, forbidden, not_implemented, internal]
            message: { type: string, description: What went wrong, for people. }
            field: { type: string, description: The offending field's JSON path or query parameter. }
            limit: { type: string, description: The limit passed (its flag name with `_`). }
            request_id: { type: string, description: "The request's id, as in the `x-request-id` response header: quote it when reporting a server error." }
    Scene:
      type: object
      description: A scene as `toonwater presets NAME` prints it; unknown fields are refused. See docs/scenes.md for every field.
      required: [domain]
      properties:
        name: { type: [string, "null"] }
        gravity: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }
        domain: { type: object }
        fluid: { type: object }
        solver: { type: object }
        blocks: { type: array, items: { type: object } }
        spheres: { type: array, items: { type: object } }
        emitters: { type: array, items: { type: object } }
        obstacles:
          type: array
          description: Boxes (`shape`, `min`, `max`), balls (`shape`, `center`, `radius`) and ramps (`shape` `ramp`, `from` and `to` as (x, z) with `to` at the larger x; the solid under that line, across the tank in y), metres; each may carry `motion` (`velocity` m/s, `start` s, `stop` s), at rest before `start` and after `stop`.
          items: { type: object }
        seed: { type: integer }
        jitter: { type: number }
        quality: { type: string, enum: [draft, preview, final] }
        probes:
          type: array
          description: Probes sampled while the scene runs (`kind` `height` with `name` and `position` [x, y]; `pressure` with `name`, `position` [x, y, z] and `normal`; `front` with `name` and `direction`); see docs/scenes.md, "Probes".
          items: { type: object }
        probe_every_substeps: { type: integer, minimum: 1, description: "Sample the probes every N substeps; absent: at the start of every frame." }
        camera:
          type: object
          description: The scene's own shot, which frames take unless the request names a camera; see docs/scenes.md, "Camera".
          additionalProperties: false
          properties:
            view: { type: string, enum: [front, three_quarter, top], default: three_quarter, description: "The view frames take by default." }
            frame:
              type: object
              description: The box, metres, every named view fits in the image instead of the whole domain; inside the domain, `max` above `min` on every axis.
              required: [min, max]
              additionalProperties: false
              properties:
                min: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }
                max: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }
    ProbeSeries:
      type: object
      required: [probes, time, values, dropped]
      properties:
        probes:
          type: array
          items:
            type: object
            required: [name, kind, unit]
            properties:
              name: { type: string }
              kind: { type: string, enum: [height, pressure, front] }
              unit: { type: string, enum: [m, Pa] }
        time: { type: array, items: { type: number }, description: "Sample times, s." }
        values:
          type: array
          description: One row per time, one value per probe (null for none).
          items: { type: array, items: { type: [number, "null"] } }
        dropped: { type: integer, description: "Oldest rows dropped to stay within 200,000." }
    CreateSession:
      type: object
      additionalProperties: false
      description: Exactly one of `preset`, `scene` and `checkpoint`.
      properties:
        checkpoint:
          type: string
          description: "Distributed mode: a session id whose latest checkpoint the new session starts from (alone: the checkpoint holds its scene)."
        preset:
          type: string
          description: A preset name, or `scaled_dam_break:N` for the benchmark dam break of about N particles (100 ≤ N ≤ 10⁷).
        scene: { $ref: "#/components/schemas/Scene" }
        overrides:
          type: object
          description: Merged into the preset or scene key by key (objects merge; arrays and values replace).
    SessionStatus:
      type: object
      required: [id, frame, time, frame_dt, particles, max_particles, particle_spacing, substeps, capped, health, heap_bytes, created_unix_s]
      properties:
        id: { type: string }
        scene: { type: [string, "null"], description: Scene name. }
        frame: { type: integer, description: Frames stepped. }
        time: { type: number, description: Simulated time, s. }
        frame_dt: { type: number, description: Frame length, s. }
        particles: { type: integer, description: Particles alive. }
        max_particles: { type: integer, description: Most particles the scene can hold (counted against the limits). }
        particle_spacing: { type: number, description: Rest spacing, m. }
        running: { type: [string, "null"], enum: [realtime, fast, null], description: Run mode, null when paused. }
        substeps: { type: integer, description: Substeps of the last frame. }
        capped: { type: boolean, description: The last frame hit solver.max_substeps. }
        health:
          type: object
          description: Health after the last frame.
          properties:
            particles: { type: integer }
            max_speed: { type: number, description: m/s }
            mean_density_deviation: { type: number }
            max_density_deviation: { type: number }
            mean_neighbours: { type: number }
            escaped: { type: integer }
            kinetic_energy: { type: number, description: J }
            potential_energy: { type: number, description: "J, gravitational, from domain.min" }
            internal_energy: { type: number, description: "J, elastic energy of muller2003's state equation (0 for dfsph)" }
        failure: { type: [string, "null"], description: "Why the simulation stopped, if it blew up or went unstable (the same message as the stream's failure message and a job's error)." }
        heap_bytes: { type: integer, description: Heap bytes of the simulation state. }
        created_unix_s: { type: integer }
    Particles:
      type: object
      required: [frame, time, count, position, velocity, density, id]
      properties:
        frame: { type: integer }
        time: { type: number, description: s }
        count: { type: integer }
        position: { type: array, items: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }, description: m, z up }
        velocity: { type: array, items: { type: array, items: { type: number }, minItems: 3, maxItems: 3 }, description: m/s }
        density: { type: array, items: { type: number }, description: kg/m³ }
        id: { type: array, items: { type: integer }, description: Stable particle ids. }
    Surface:
      type: object
      additionalProperties: false
      description: Surface parameters, as the `mesh.glb` query.
      properties:
        cell_size: { type: [number, "null"] }
        kernel_radius: { type: [number, "null"] }
        iso_level: { type: [number, "null"] }
        smoothing_iterations: { type: [integer, "null"] }
        min_particle_field: { type: [number, "null"] }
        kernel: { type: [string, "null"], enum: [anisotropic, isotropic, null], default: anisotropic, description: "As the `kernel` query; also the kernel of the job's png frames." }
        speed: { type: [boolean, "null"] }
    JobSpec:
      type: object
      additionalProperties: false
      required: [frames]
      description: Exactly one of `preset` and `scene`.
      properties:
        preset: { type: string }
        scene: { $ref: "#/components/schemas/Scene" }
        overrides: { type: object }
        frames: { type: integer, minimum: 1, description: Frames to simulate, at most `max_frames_per_job`. }
        every: { type: integer, minimum: 1, default: 1, description: Write outputs every this many frames (frames every, 2·every, …). }
        outputs:
          type: array
          items: { type: string, enum: [glb, png] }
          default: [glb]
          description: What to write per output frame.
        surface: { $ref: "#/components/schemas/Surface" }
        camera: { type: string, enum: [front, three_quarter, top], description: "Named camera for png outputs; absent, the scene's own shot." }
        style: { type: object, description: "Style for png outputs: the renderer's style fields; missing ones default." }
        width: { type: integer, minimum: 16, maximum: 4096, description: "Width of png outputs, pixels (default 640)." }
        height: { type: integer, minimum: 16, maximum: 4096, description: "Height of png outputs, pixels (default 360)." }
    Job:
      type: object
      required: [id, owner, state, frames_done, frames_total, files, archive, created_unix_s, spec]
      properties:
        id: { type: string, description: "`j` and 24 random base32 letters." }
        owner: { type: string, description: "The owner of the token that made it; `anonymous` on a loopback server without tokens and for records from before owners were kept." }
        state:
          type: string
          enum: [queued, running, done, failed, cancelled, interrupted, corrupt]
          description: "`interrupted`: the server stopped while it was queued or running; its finished files remain and `POST /v1/jobs/{id}/resume` goes on from there. `corrupt`: its record could not be written (resume once fixed) or read back at start (delete only)."
        frames_done: { type: integer, description: Frames simulated so far. }
        frames_total: { type: integer }
        eta_s: { type: [number, "null"], description: Estimated seconds left while running. }
        files: { type: array, items: { type: string }, description: Files written, in frame order. }
        archive: { type: boolean, description: Whether archive.tar can be downloaded. }
        error: { type: [string, "null"] }
        created_unix_s: { type: integer }
        resumes: { type: integer, description: How many times it was resumed. }
        bytes: { type: integer, description: "Bytes of its files on disk, counted against `owner_max_stored_bytes` and `--job-max-bytes`." }
        spec: { $ref: "#/components/schemas/JobSpec" }
        progress:
          description: Distributed mode only.
          type: object
          required: [segments_done, segments_total, renders_done, renders_total, running, failed_attempts]
          properties:
            segments_done: { type: integer }
            segments_total: { type: integer }
            renders_done: { type: integer }
            renders_total: { type: integer }
            running: { type: integer, description: Tasks running now. }
            failed_attempts: { type: integer, description: Attempts that failed or whose lease ran out. }
        tasks:
          description: "Distributed mode, `GET /v1/jobs/{id}` only: every task in plan order."
          type: array
          items: { $ref: "#/components/schemas/Task" }
    Task:
      type: object
      required: [id, kind, first_frame, last_frame, state, attempts, failed_workers]
      properties:
        id: { type: integer }
        kind: { type: string, enum: [segment, render, archive, noop] }
        first_frame: { type: integer }
        last_frame: { type: integer }
        state: { type: string, enum: [waiting, ready, running, done, failed, cancelled] }
        attempts: { type: integer }
        worker: { type: [string, "null"], description: The worker of the latest attempt. }
        failed_workers: { type: array, items: { type: string }, description: Workers whose attempt failed or whose lease ran out. }
        last_error: { type: [string, "null"] }
        seconds: { type: [number, "null"], description: Seconds the latest attempt took or has taken so far. }
    Worker:
      type: object
      required: [id, host, pid, state, heartbeat_age_s, uptime_s, tasks_done, tasks_per_minute, busy_s]
      properties:
        id: { type: string }
        host: { type: string }
        pid: { type: integer }
        state: { type: string, enum: [live, silent, stopped], description: "`silent`: no heartbeat for 10 s (killed, stalled or cut off)." }
        heartbeat_age_s: { type: number }
        uptime_s: { type: number }
        current_task:
          type: [object, "null"]
          properties:
            id: { type: integer }
            job: { type: [string, "null"] }
            kind: { type: string }
            first_frame: { type: integer }
            last_frame: { type: integer }
        tasks_done: { type: integer }
        tasks_per_minute: { type: number, description: Tasks finished in the last 60 s. }
        busy_s: { type: number }
