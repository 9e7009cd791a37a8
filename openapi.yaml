openapi: 3.1.0
info:
  title: dancegraph
  version: 0.1.0
  summary: Music in, dance out.
  description: |
    Upload a music file; a job analyses it and walks a motion graph of dance
    clips for the path that fits the music, then time-warps it onto the beats.
    Poll the job, then download the dance as BVH (or JSON) and its match report.
    Every error is an `application/problem+json` document with a stable `code`
    (the `ErrorCode` schema; docs/api.md gives each code's status and title).
  license:
    name: MIT
    identifier: MIT
servers:
  - url: http://127.0.0.1:8080
tags:
  - name: generation
  - name: jobs
  - name: library
  - name: operations
  - name: viewer
paths:
  /:
    get:
      tags: [viewer]
      operationId: viewer
      summary: The web viewer
      description: |
        A single page, compiled into the binary: upload a song, follow the job,
        play the dance in 3D in sync with the song, compare matched and random,
        see both self-similarity matrices, browse the library. It loads only
        `/assets/*` and this API (a `Content-Security-Policy` keeps it to this
        origin). See docs/viewer.md.
      responses:
        "200":
          description: The page.
          headers:
            ETag:
              schema: { type: string }
          content:
            text/html:
              schema: { type: string }
        "304":
          description: Unchanged since the `If-None-Match` validator.
  /assets/{name}:
    get:
      tags: [viewer]
      operationId: viewerAsset
      summary: A script, style sheet or icon of the viewer (three.js included)
      parameters:
        - name: name
          in: path
          required: true
          schema: { type: string, examples: [main.js, three.module.js, style.css] }
      responses:
        "200":
          description: The file.
          headers:
            ETag:
              schema: { type: string }
          content:
            text/javascript:
              schema: { type: string }
            text/css:
              schema: { type: string }
            image/svg+xml:
              schema: { type: string }
            text/plain:
              schema: { type: string }
        "304":
          description: Unchanged since the `If-None-Match` validator.
        "404": { $ref: "#/components/responses/Problem" }
  /generate:
    post:
      tags: [generation]
      operationId: generate
      summary: Queue a dance generation for a music file
      description: |
        Either `multipart/form-data` with the music in a `file` part and the
        options as fields, or the raw audio as the body (`audio/*`,
        `application/octet-stream`, or a video container as browsers label
        one: a music video's sound track is danced) with the options in the
        query string.
        Uploads that are no known audio container are refused at once
        (`not_audio`); problems found while decoding (truncated or hostile
        files, silence, too long, no beat) fail the job with that code.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
        - $ref: "#/components/parameters/Strategy"
        - $ref: "#/components/parameters/Seed"
        - $ref: "#/components/parameters/Format"
        - $ref: "#/components/parameters/Fps"
        - $ref: "#/components/parameters/StyleParam"
        - $ref: "#/components/parameters/Rig"
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [file]
              additionalProperties: false
              properties:
                file:
                  type: string
                  contentMediaType: application/octet-stream
                  minLength: 1
                  description: |
                    The music (WAV, Ogg Vorbis or Opus, FLAC, MP3, AAC/MP4, AIFF, WebM, ...). Also accepted as
                    `music` or `audio`. Bytes that are no known audio container are
                    refused with 422 `not_audio`.
                strategy: { $ref: "#/components/schemas/Strategy" }
                seed: { type: integer, minimum: 0, maximum: 18446744073709551615 }
                format: { $ref: "#/components/schemas/Format" }
                fps: { type: number, minimum: 1, maximum: 240 }
                style: { $ref: "#/components/schemas/Style" }
                rig: { type: integer, description: "Id of a rig (`GET /rigs`) to put the dance on." }
          audio/*:
            schema: { type: string, contentMediaType: audio/*, minLength: 1 }
          video/webm:
            schema: { type: string, contentMediaType: video/webm, minLength: 1 }
          video/mp4:
            schema: { type: string, contentMediaType: video/mp4, minLength: 1 }
          video/ogg:
            schema: { type: string, contentMediaType: video/ogg, minLength: 1 }
          video/x-matroska:
            schema: { type: string, contentMediaType: video/x-matroska, minLength: 1 }
          video/quicktime:
            schema: { type: string, contentMediaType: video/quicktime, minLength: 1 }
          application/octet-stream:
            schema: { type: string, contentMediaType: application/octet-stream, minLength: 1 }
      responses:
        "202":
          description: The job is queued (or, with a known Idempotency-Key, the earlier job).
          headers:
            Location:
              description: The job's status URL.
              schema: { type: string }
            Idempotent-Replayed:
              description: "`true` when an earlier job with the same key was returned."
              schema: { type: string }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Accepted" }
        "400": { $ref: "#/components/responses/Problem" }
        "404": { $ref: "#/components/responses/Problem" }
        "413": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "422":
          description: |
            The upload is no known audio container (`not_audio`), or the
            Idempotency-Key was first used with another upload or other options
            (`idempotency_key_reused`).
          content:
            application/problem+json:
              schema: { $ref: "#/components/schemas/Problem" }
        "503": { $ref: "#/components/responses/Unavailable" }
  /jobs:
    get:
      tags: [jobs]
      operationId: listJobs
      summary: List jobs, newest first
      parameters:
        - name: limit
          in: query
          schema: { type: integer, minimum: 1, maximum: 100, default: 20 }
        - name: offset
          in: query
          schema: { type: integer, minimum: 0, maximum: 1000000000, default: 0 }
        - name: state
          in: query
          schema: { $ref: "#/components/schemas/JobState" }
      responses:
        "200":
          description: One page of jobs.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/JobList" }
        "400": { $ref: "#/components/responses/Problem" }
  /jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job's state and progress
      responses:
        "200":
          description: The job.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/Problem" }
    delete:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a queued or running job
      responses:
        "200":
          description: The job, now cancelled.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
  /jobs/{id}/result:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getResult
      summary: The generated dance
      description: |
        `?format=bvh|json|bvh-json|glb` (docs/output-formats.md), else by
        `Accept` (`text/plain` or `application/octet-stream` for BVH,
        `application/json` for JSON v2, `model/gltf-binary` for glTF), else
        the format the job was created with. On a rig the dance is on the
        rig's skeleton.
      parameters:
        - name: format
          in: query
          schema: { $ref: "#/components/schemas/Format" }
        - $ref: "#/components/parameters/IfNoneMatch"
      responses:
        "200":
          description: The dance, streamed.
          headers:
            Content-Disposition:
              description: "`attachment; filename=\"dance-<id>.<extension>\"`."
              schema: { type: string }
            ETag: { $ref: "#/components/headers/ETag" }
            Cache-Control: { $ref: "#/components/headers/CacheControl" }
          content:
            text/plain:
              schema: { type: string, description: BVH text }
            application/octet-stream:
              schema: { type: string, description: BVH text (or glTF when the job's format is glb) }
            application/json:
              schema:
                type: object
                description: "JSON v2 (schemas/dance-v2.schema.json), or with `format=bvh-json` the BVH's hierarchy and channel values."
            model/gltf-binary:
              schema: { type: string, contentMediaType: model/gltf-binary, description: "Binary glTF 2.0: skinned skeleton, one animation." }
        "304": { $ref: "#/components/responses/NotModified" }
        "400": { $ref: "#/components/responses/Problem" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
  /jobs/{id}/report:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getReport
      summary: The match report of a finished job
      parameters:
        - $ref: "#/components/parameters/IfNoneMatch"
      responses:
        "200":
          description: The report.
          headers:
            ETag: { $ref: "#/components/headers/ETag" }
            Cache-Control: { $ref: "#/components/headers/CacheControl" }
          content:
            application/json:
              schema: { type: object }
        "304": { $ref: "#/components/responses/NotModified" }
        "404": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
  /jobs/{id}/audio:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobAudio
      summary: The job's uploaded music, byte for byte
      description: |
        The bytes as uploaded, with the upload's content type (`audio/*`, or
        the video container's type it came as; `application/octet-stream` when
        it named none). A single byte range
        answers `206` with `Content-Range`, so a player can seek; several
        ranges get the whole file (`200`); a range outside the file is `416`
        with `Content-Range: bytes */<length>`.
      parameters:
        - name: Range
          in: header
          schema: { type: string, examples: ["bytes=0-65535", "bytes=-4096"] }
      responses:
        "200":
          description: The whole upload.
          headers:
            Accept-Ranges:
              schema: { type: string, const: bytes }
          content:
            audio/*:
              schema: { type: string, contentMediaType: audio/* }
            video/*:
              schema: { type: string, contentMediaType: video/* }
            application/octet-stream:
              schema: { type: string, contentMediaType: application/octet-stream }
        "206":
          description: One byte range of the upload.
          headers:
            Content-Range:
              description: "`bytes <first>-<last>/<length>`"
              schema: { type: string }
          content:
            audio/*:
              schema: { type: string, contentMediaType: audio/* }
            video/*:
              schema: { type: string, contentMediaType: video/* }
            application/octet-stream:
              schema: { type: string, contentMediaType: application/octet-stream }
        "404": { $ref: "#/components/responses/Problem" }
        "416":
          description: The range lies outside the upload (`range_not_satisfiable`).
          headers:
            Content-Range:
              description: "`bytes */<length>`"
              schema: { type: string }
          content:
            application/problem+json:
              schema: { $ref: "#/components/schemas/Problem" }
  /motions:
    get:
      tags: [library]
      operationId: listMotions
      summary: The clips of the motion library
      responses:
        "200":
          description: The clips with their metadata.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/MotionList" }
        "503": { $ref: "#/components/responses/Problem" }
    post:
      tags: [library]
      operationId: uploadMotion
      summary: Add a BVH clip; it is validated, ingested and the graph rebuilt
      security:
        - admin: []
      parameters:
        - name: name
          in: query
          description: |
            Clip name (default: the file name of the multipart part, else one made
            from the content). Control characters are refused.
          schema: { type: string, maxLength: 200, pattern: "^[^\\u0000-\\u001F\\u007F-\\u009F]*$" }
      requestBody:
        required: true
        description: |
          BVH text, plain or gzipped. Text that is no valid BVH is refused with 422
          and the parser's code (`not_bvh`, `bad_hierarchy`, `bad_frame_time`, ...).
        content:
          text/plain:
            schema: { type: string, description: BVH text, minLength: 1 }
          application/octet-stream:
            schema: { type: string, description: BVH text, minLength: 1 }
          multipart/form-data:
            schema:
              type: object
              required: [file]
              additionalProperties: false
              properties:
                file: { type: string, contentMediaType: application/octet-stream, minLength: 1 }
      responses:
        "201":
          description: The ingest report.
          content:
            application/json:
              schema: { type: object }
        "409":
          description: The same motion is already in the library (`duplicate_clip`).
          content:
            application/problem+json:
              schema: { $ref: "#/components/schemas/Problem" }
        "400": { $ref: "#/components/responses/Problem" }
        "401": { $ref: "#/components/responses/Problem" }
        "403": { $ref: "#/components/responses/Problem" }
        "413": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "422": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Problem" }
  /motions/{id}:
    delete:
      tags: [library]
      operationId: deleteMotion
      summary: Remove a clip and rebuild the graph
      security:
        - admin: []
      parameters:
        - name: id
          in: path
          required: true
          schema: { type: integer }
      responses:
        "204":
          description: Deleted.
        "401": { $ref: "#/components/responses/Problem" }
        "403": { $ref: "#/components/responses/Problem" }
        "404": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Problem" }
  /motions/{id}/bvh:
    get:
      tags: [library]
      operationId: getMotionBvh
      summary: One library clip as BVH, on the library skeleton as the generator uses it
      parameters:
        - name: id
          in: path
          required: true
          schema: { type: integer }
      responses:
        "200":
          description: The clip.
          content:
            text/plain:
              schema: { type: string, description: BVH text }
        "404": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Problem" }
  /rigs:
    get:
      tags: [library]
      operationId: listRigs
      summary: The characters a dance can be put on
      responses:
        "200":
          description: The stored rigs.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/RigList" }
    post:
      tags: [library]
      operationId: uploadRig
      summary: Add a character skeleton (BVH hierarchy or glTF skin)
      description: |
        A BVH (its offsets are the rest pose; at least one frame) or a glTF
        skin (`.glb`, or `.gltf` JSON: the joint nodes' transforms are the rest
        pose). Joints get body roles from the naming convention (`preset`,
        detected by default: cmu, mixamo, smpl, unreal, daz) and from
        `mapping`, a JSON object of role to joint name (roles are SMPL's 24
        joint names). Pelvis, hips, knees and ankles are required
        (`invalid_rig` otherwise).
      security:
        - admin: []
      parameters:
        - name: name
          in: query
          description: "Rig name (default: the file name of the multipart part, else `rig-` and 8 hex digits of the content's SHA-256). Control characters are refused."
          schema: { type: string, maxLength: 200, pattern: "^[^\\u0000-\\u001F\\u007F-\\u009F]*$" }
        - name: preset
          in: query
          schema: { $ref: "#/components/schemas/RigPreset" }
        - name: mapping
          in: query
          description: JSON object, role name (SMPL's 24 joint names) to joint name.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/RigMapping" }
        - name: unit_m
          in: query
          description: Metres per unit of a BVH whose unit is not recognised.
          schema: { type: number, exclusiveMinimum: 0, maximum: 1000 }
      requestBody:
        required: true
        content:
          text/plain:
            schema: { type: string, minLength: 1, description: BVH text }
          application/octet-stream:
            schema: { type: string, minLength: 1, description: BVH or glTF }
          model/gltf-binary:
            schema: { type: string, minLength: 1, contentMediaType: model/gltf-binary }
          model/gltf+json:
            schema: { type: object }
          multipart/form-data:
            schema:
              type: object
              required: [file]
              additionalProperties: false
              properties:
                file: { type: string, minLength: 1, contentMediaType: application/octet-stream }
                name: { type: string, maxLength: 200, pattern: "^[^\\u0000-\\u001F\\u007F-\\u009F]*$" }
                preset: { $ref: "#/components/schemas/RigPreset" }
                mapping: { $ref: "#/components/schemas/RigMapping" }
                unit_m: { type: number, exclusiveMinimum: 0, maximum: 1000 }
            encoding:
              mapping: { contentType: application/json }
      responses:
        "201":
          description: The stored rig, with the role of each mapped joint.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Rig" }
        "400": { $ref: "#/components/responses/Problem" }
        "401": { $ref: "#/components/responses/Problem" }
        "403": { $ref: "#/components/responses/Problem" }
        "413": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "422": { $ref: "#/components/responses/Problem" }
  /graph:
    get:
      tags: [library]
      operationId: getGraph
      summary: Size and version of the motion graph in service
      responses:
        "200":
          description: The graph.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Graph" }
        "503": { $ref: "#/components/responses/Problem" }
  /healthz:
    get:
      tags: [operations]
      operationId: healthz
      summary: Liveness probe
      responses:
        "200":
          description: The process is up.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status: { type: string, const: ok }
  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: Readiness probe (database answers, library loaded, not stopping)
      responses:
        "200":
          description: Ready.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Readiness" }
        "503":
          description: Not ready.
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Readiness" }
  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics
      responses:
        "200":
          description: Prometheus text format 0.0.4.
          content:
            text/plain:
              schema: { type: string }
  /openapi.yaml:
    get:
      tags: [operations]
      operationId: openapi
      summary: This document
      responses:
        "200":
          description: OpenAPI 3.1 in YAML.
          content:
            application/yaml:
              schema: { type: string }
components:
  securitySchemes:
    admin:
      type: http
      scheme: bearer
      description: The token set with DANCEGRAPH_ADMIN_TOKEN; without one the library routes answer 403.
  headers:
    ETag:
      description: A result never changes; send it back in `If-None-Match` to get 304.
      schema: { type: string }
    CacheControl:
      schema: { type: string }
  parameters:
    IfNoneMatch:
      name: If-None-Match
      in: header
      description: Entity tags from an earlier answer; a match gets 304 Not Modified.
      schema: { type: string }
    JobId:
      name: id
      in: path
      required: true
      schema: { type: string }
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      description: A retried request with the same key gets the same job back.
      schema: { type: string, minLength: 1, maxLength: 255 }
    Strategy:
      name: strategy
      in: query
      description: Raw-body uploads only (multipart sends it as a field).
      schema: { $ref: "#/components/schemas/Strategy" }
    Seed:
      name: seed
      in: query
      schema: { type: integer, minimum: 0, maximum: 18446744073709551615, default: 0 }
    Format:
      name: format
      in: query
      schema: { $ref: "#/components/schemas/Format" }
    Fps:
      name: fps
      in: query
      schema: { type: number, minimum: 1, maximum: 240, default: 30 }
    StyleParam:
      name: style
      in: query
      description: Raw-body uploads only (multipart sends it as a field).
      schema: { $ref: "#/components/schemas/Style" }
    Rig:
      name: rig
      in: query
      description: Id of a rig (`GET /rigs`) to put the dance on; 404 `unknown_rig` if there is none.
      schema: { type: integer }
  responses:
    NotModified:
      description: The stored result is the one the client has.
      headers:
        ETag: { $ref: "#/components/headers/ETag" }
    Problem:
      description: An error (see `code`).
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
    Unavailable:
      description: |
        Queue full (`queue_full`), shutting down (`shutting_down`) or the database
        cannot be written (`storage_unavailable`); retry after `Retry-After` seconds.
      headers:
        Retry-After:
          schema: { type: integer }
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
  schemas:
    Strategy:
      type: string
      enum: [matched, random]
      default: matched
    Format:
      type: string
      enum: [bvh, json, bvh-json, glb]
      default: bvh
    ErrorCode:
      type: string
      description: The stable code of a problem document (docs/api.md gives each one's status and title).
      enum:
        - bad_request
        - empty_upload
        - missing_file
        - invalid_option
        - unknown_option
        - unknown_style
        - invalid_idempotency_key
        - no_input
        - unauthorized
        - library_admin_disabled
        - not_found
        - unknown_job
        - unknown_clip
        - unknown_rig
        - method_not_allowed
        - not_acceptable
        - request_timeout
        - job_not_finished
        - job_failed
        - job_cancelled
        - job_already_finished
        - duplicate_clip
        - payload_too_large
        - uri_too_long
        - unsupported_media_type
        - range_not_satisfiable
        - idempotency_key_reused
        - headers_too_large
        - empty
        - too_large
        - too_long
        - too_many_channels
        - bad_sample_rate
        - unsupported_format
        - not_audio
        - truncated
        - decode_failed
        - silence
        - no_beat
        - no_music_segments
        - not_bvh
        - bad_gzip
        - bad_hierarchy
        - bad_frame_time
        - too_many_frames
        - frame_count_mismatch
        - channel_count_mismatch
        - bad_number
        - parse_failed
        - no_motion
        - topology_mismatch
        - too_short
        - missing_joints
        - invalid_rig
        - io
        - bad_options
        - cancelled
        - interrupted
        - empty_library
        - unknown_library
        - library_not_loaded
        - queue_full
        - shutting_down
        - storage_unavailable
        - no_path
        - invalid_graph
        - invalid_music_features
        - invalid_music_stats
        - invalid_correlation_model
        - bundled_library_missing
        - database_error
        - database_corrupt
        - internal_error
    RigMapping:
      type: object
      description: Role name (SMPL's 24 joint names) to the rig's joint name.
      additionalProperties: { type: string }
    RigPreset:
      type: string
      enum: [auto, cmu, mixamo, smpl, unreal, daz]
      default: auto
    Rig:
      type: object
      required: [id, name, format, joints, mapped_joints, unit_m, height_m]
      properties:
        id: { type: integer }
        name: { type: string }
        format: { type: string, enum: [bvh, gltf] }
        joints: { type: integer, minimum: 1 }
        mapped_joints: { type: integer, minimum: 0 }
        preset: { type: [string, "null"] }
        unit_m: { type: number, exclusiveMinimum: 0 }
        height_m: { type: number, minimum: 0 }
        created_at: { type: string }
        roles:
          type: object
          description: Role name to joint name.
          additionalProperties: { type: string }
    RigList:
      type: object
      required: [rigs]
      properties:
        rigs:
          type: array
          items: { $ref: "#/components/schemas/Rig" }
    JobState:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Problem:
      type: object
      required: [type, title, status, detail, code]
      properties:
        type: { type: string }
        title: { type: string }
        status: { type: integer, minimum: 400, maximum: 599 }
        detail: { type: string }
        code: { $ref: "#/components/schemas/ErrorCode" }
    Accepted:
      type: object
      required: [job_id, status_url, result_url]
      properties:
        job_id: { type: string }
        status_url: { type: string }
        result_url: { type: string }
    Options:
      type: object
      required: [strategy, seed, fps, format]
      properties:
        strategy: { $ref: "#/components/schemas/Strategy" }
        seed: { type: integer, minimum: 0 }
        fps: { type: number }
        format: { $ref: "#/components/schemas/Format" }
        style:
          description: The style the dance was restricted to; null for any.
          oneOf:
            - { type: "null" }
            - { type: string }
        rig:
          type: object
          description: The rig the dance is put on.
          properties:
            id: { type: integer }
            name: { type: string }
    Job:
      type: object
      required: [job_id, state, progress, stage, created_at, updated_at]
      properties:
        job_id: { type: string }
        state: { $ref: "#/components/schemas/JobState" }
        progress: { type: number, minimum: 0, maximum: 1 }
        stage: { type: string }
        created_at: { type: string }
        updated_at: { type: string }
        started_at: { type: string }
        finished_at: { type: string }
        options: { $ref: "#/components/schemas/Options" }
        result_url: { type: string }
        report_url: { type: string }
        attempts:
          type: integer
          minimum: 0
          description: Runs started; a job whose server stopped while running it is run once more.
        warnings:
          type: array
          items: { type: string }
          description: What to know about a run that succeeded (e.g. the audio was cut short, or the music keeps no steady beat).
        error: { $ref: "#/components/schemas/Problem" }
    JobList:
      type: object
      required: [jobs, total, limit, offset]
      properties:
        jobs:
          type: array
          items: { $ref: "#/components/schemas/Job" }
        total: { type: integer, minimum: 0 }
        limit: { type: integer }
        offset: { type: integer }
        next_offset: { type: integer }
    MotionList:
      type: object
      required: [library, clips]
      properties:
        library: { type: string }
        version: { type: [integer, "null"] }
        clips: { type: array, items: { type: object } }
    Graph:
      type: object
      required: [library, version, clips, nodes, edges]
      properties:
        library: { type: string }
        version: { type: integer }
        clips: { type: integer, minimum: 0 }
        nodes: { type: integer, minimum: 0 }
        edges: { type: integer, minimum: 0 }
        natural_edges: { type: integer, minimum: 0 }
        transition_edges: { type: integer, minimum: 0 }
        nodes_per_style:
          type: object
          description: Graph nodes (16-beat windows) per style; `mixed` counts windows across styles.
          additionalProperties: { type: integer, minimum: 0 }
    Style:
      type: string
      pattern: "^[A-Za-z0-9_-]{1,32}$"
      description: |
        Restrict the dance to one style of the library (the bundled one has modern, salsa,
        lambada and charleston); `any` (the default) uses every style. A style the library
        does not have is refused with 400 `unknown_style`.
      examples: [any, salsa, modern, lambada, charleston]
    Readiness:
      type: object
      required: [ready, database, writable, library, shutting_down, queue_depth]
      properties:
        ready: { type: boolean }
        database: { type: boolean }
        writable: { type: boolean, description: The database can be written (false when the disk is full). }
        storage_error: { type: string }
        library: { type: object }
        shutting_down: { type: boolean }
        queue_depth: { type: integer, minimum: 0 }
