openapi: 3.0.3
# Kept valid and in step with the server by tests/server/openapi_check.py: "static" checks the
# document against the official OAS 3.0 schema, "live" drives a real `tracevol serve` through
# every route below and checks each answer's status, Content-Type, headers and JSON body.
# Descriptions that hold a comma are quoted: in a one-line {...} mapping a bare comma ends the
# value.
info:
  title: tracevol job server
  version: "1"
  description: >
    Render jobs for 3D flow fields (docs/api.md). A job is a render spec (docs/spec.md) and,
    unless the spec names a builtin field, an uploaded field file.


    Every error is JSON (`Error`); its `error` code says which case of the status it is
    (docs/api.md, Errors). The connection layer checks each request head before any route
    runs (RFC 9112), so every operation may also answer 400 (a malformed head), 408, 411, 414,
    431, 503 (`too_many_connections`) and 505; and 500 for a bug.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: >
        With --token-file, every route but /healthz and /readyz wants
        `Authorization: Bearer <first line of the file>` (the scheme in any case).
        Without it no route wants a token.
  parameters:
    id:
      name: id
      in: path
      required: true
      description: the job's id, a random (version 4) UUID in lower case
      schema: {type: string, format: uuid}
    n:
      name: n
      in: path
      required: true
      description: the frame's index, from 0 in frame order (views within a frame)
      schema: {type: integer, minimum: 0, maximum: 999999999}
    format:
      name: format
      in: query
      description: png (the default when the job wrote PNG frames) or exr; anything else is 400
      schema: {type: string, enum: [png, exr]}
    name:
      name: name
      in: path
      required: true
      description: "a file of the report's `files` list, or report.json (slashes allowed: frames/frame_0000.png)"
      schema: {type: string}
      example: report.json
    IfNoneMatch:
      name: If-None-Match
      in: header
      description: "ETags (weakly compared) or *: 304 when one is this output's"
      schema: {type: string}
    Range:
      name: Range
      in: header
      description: >
        `bytes=` one range, a suffix (-N) or an open end (N-); overlapping or adjacent ranges
        merge. Several disjoint ranges, other units and syntax errors are ignored (200).
      schema: {type: string, example: bytes=0-1023}
    IfRange:
      name: If-Range
      in: header
      description: an ETag; the Range applies only when it is this output's (strongly compared)
      schema: {type: string}
  headers:
    ETag:
      description: a strong ETag, the content hash
      required: true
      schema: {type: string, pattern: '^"[^"]+"$'}
    AcceptRanges:
      required: true
      schema: {type: string, enum: [bytes]}
    ContentRange:
      description: the bytes sent, of the whole size
      required: true
      schema: {type: string, pattern: '^bytes [0-9]+-[0-9]+/[0-9]+$'}
    ContentRangeUnsatisfied:
      description: the output's size
      required: true
      schema: {type: string, pattern: '^bytes \*/[0-9]+$'}
    ContentDisposition:
      schema: {type: string}
    CacheControl:
      description: outputs of a finished job never change
      schema: {type: string}
    RetryAfter:
      description: seconds to wait before trying again
      required: true
      schema: {type: integer, minimum: 1}
    WWWAuthenticate:
      required: true
      schema: {type: string, pattern: '^Bearer( |$)'}
    Location:
      description: the job's URL, /v1/jobs/{id}
      required: true
      schema: {type: string, pattern: '^/v1/jobs/[0-9a-f-]{36}$'}
  schemas:
    Error:
      type: object
      required: [error, detail]
      additionalProperties: false
      properties:
        error: {type: string, description: "a code: the case of the status (docs/api.md, Errors)", example: bad_spec}
        detail: {type: string}
        pointer: {type: string, description: the JSON pointer of the first bad key, example: /views/0/thickness}
        errors:
          type: array
          description: "bad_spec: every error of the spec"
          items:
            type: object
            required: [pointer, message]
            additionalProperties: false
            properties:
              pointer: {type: string}
              message: {type: string}
        retry_after_s: {type: number, description: "queue_full: as Retry-After"}
    JobError:
      description: why a job failed or was cancelled
      allOf:
        - $ref: '#/components/schemas/Error'
        - properties:
            error: {enum: [bad_spec, bad_field, too_large, unsupported, timeout, io_error, cancelled, internal, slurm_refused, chain_failed]}
    Job:
      type: object
      required: [id, url, state, stage, progress, created, started, finished, attempts, upload_bytes]
      additionalProperties: false
      properties:
        id: {type: string, format: uuid}
        url: {type: string}
        state: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        stage:
          type: string
          nullable: true
          description: the stage running or last run; null before the first
          enum: [field, lines, coherence, trace_volume, normals, frames, outputs, null]
        progress: {type: number, minimum: 0, maximum: 1, description: of the current stage}
        created: {type: string, format: date-time}
        started: {type: string, format: date-time, nullable: true}
        finished: {type: string, format: date-time, nullable: true}
        attempts: {type: integer, minimum: 0, description: runs started (a restart after a crash counts)}
        upload_bytes: {type: integer, minimum: 0}
        owner: {type: string, description: "the token name that submitted it (named tokens only)"}
        cancel_requested: {type: boolean, description: "only while a running job is asked to stop"}
        error: {$ref: '#/components/schemas/JobError'}
        links:
          type: object
          description: once it succeeded
          required: [frames, archive, report]
          additionalProperties: false
          properties:
            frames: {type: string}
            archive: {type: string}
            report: {type: string}
        report: {type: object, description: "report.json of a succeeded job (status only, not in listings)"}
    JobList:
      type: object
      required: [jobs, next_page_token]
      additionalProperties: false
      properties:
        jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
        next_page_token: {type: string, nullable: true, description: "pass as page_token for the next page; null on the last"}
    FrameList:
      type: object
      required: [id, frames]
      additionalProperties: false
      properties:
        id: {type: string, format: uuid}
        frames:
          type: array
          items:
            type: object
            required: [index, format, name, url, content_type, bytes, etag]
            additionalProperties: false
            properties:
              index: {type: integer, minimum: 0, description: among the frames of its format}
              format: {type: string, enum: [png, exr]}
              name: {type: string, example: frames/frame_0000.png}
              url: {type: string}
              content_type: {type: string, enum: [image/png, image/x-exr]}
              bytes: {type: integer, minimum: 0}
              etag: {type: string}
    Health:
      type: object
      required: [status]
      additionalProperties: false
      properties:
        status: {type: string, enum: [ok]}
    Readiness:
      type: object
      required: [ready, workers]
      additionalProperties: false
      properties:
        ready: {type: boolean}
        workers:
          type: array
          items:
            type: object
            required: [state]
            additionalProperties: false
            properties:
              state: {type: string, enum: [starting, no_gl, idle, busy]}
              executor: {type: string, enum: [slurm], description: "--executor slurm: the worker follows Slurm chains and has no GL context"}
              error: {type: string, description: "no_gl: why the worker has no GL context"}
              gl:
                type: object
                required: [backend, renderer, version]
                additionalProperties: false
                properties:
                  backend: {type: string, example: egl}
                  renderer: {type: string}
                  version: {type: string}
  responses:
    Job:
      description: The job
      content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}
    NotModified:
      description: Not modified (If-None-Match lists this output's ETag or is *)
      headers:
        ETag: {$ref: '#/components/headers/ETag'}
    Frame:
      description: The frame
      headers:
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
        Cache-Control: {$ref: '#/components/headers/CacheControl'}
        Content-Disposition: {$ref: '#/components/headers/ContentDisposition'}
      content:
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
    FramePart:
      description: Part of the frame (Range)
      headers:
        Content-Range: {$ref: '#/components/headers/ContentRange'}
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
      content:
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
    Artifact:
      description: The file, typed by its extension
      headers:
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
        Cache-Control: {$ref: '#/components/headers/CacheControl'}
        Content-Disposition: {$ref: '#/components/headers/ContentDisposition'}
      content:
        application/json: {schema: {type: object, description: report.json}}
        application/xml: {schema: {type: string, format: binary, description: "coherence.vti, trace.vti (VTK XML image data)"}}
        application/octet-stream: {schema: {type: string, format: binary, description: lines.vtk (VTK legacy POLYDATA)}}
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
        video/mp4: {schema: {type: string, format: binary, description: "video.mp4 (H.264), output.video"}}
        video/webm: {schema: {type: string, format: binary, description: "video.webm (VP9), output.video"}}
    ArtifactPart:
      description: Part of the file (Range)
      headers:
        Content-Range: {$ref: '#/components/headers/ContentRange'}
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
      content:
        application/json: {schema: {type: string, format: binary, description: a slice of report.json}}
        application/xml: {schema: {type: string, format: binary}}
        application/octet-stream: {schema: {type: string, format: binary}}
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
        video/mp4: {schema: {type: string, format: binary, description: "a byte range of a video, for seeking"}}
        video/webm: {schema: {type: string, format: binary}}
    Archive:
      description: "Every output as one uncompressed ustar archive {id}.tar, entries under {id}/"
      headers:
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
        Content-Disposition: {$ref: '#/components/headers/ContentDisposition'}
      content:
        application/x-tar: {schema: {type: string, format: binary}}
    ArchivePart:
      description: Part of the archive (Range)
      headers:
        Content-Range: {$ref: '#/components/headers/ContentRange'}
        ETag: {$ref: '#/components/headers/ETag'}
        Accept-Ranges: {$ref: '#/components/headers/AcceptRanges'}
      content:
        application/x-tar: {schema: {type: string, format: binary}}
    BadRequest:
      description: "A bad spec, field, query or multipart body; or a malformed request head"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [bad_spec, bad_field, bad_query, bad_request]}}
    Unauthorized:
      description: No or a wrong bearer token (only with --token-file)
      headers:
        WWW-Authenticate: {$ref: '#/components/headers/WWWAuthenticate'}
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [unauthorized]}}
    NotFound:
      description: "No such job, frame, artifact or route"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [not_found]}}
    RequestTimeout:
      description: The head did not arrive within --header-timeout, or the body came slower than --io-timeout allows
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [request_timeout]}}
    Conflict:
      description: "Cancelling a finished job; outputs of a job that has none (yet); an Idempotency-Key reused for another body"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [already_finished, no_outputs, idempotency_key_reused]}}
    LengthRequired:
      description: "A request with Transfer-Encoding (chunked): send a Content-Length"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [length_required]}}
    TooLarge:
      description: "The upload is above --max-upload, the spec above 16 MiB, a submission's body above the two together, or the body of another request above 64 KiB; the field's declared size, or the spec's memory estimate, is above --job-memory"
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [upload_too_large, body_too_large, field_too_large, job_too_large]}}
    UriTooLong:
      description: A request target over 8 KiB
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [uri_too_long]}}
    UnsupportedMediaType:
      description: A body that is neither multipart/form-data nor application/json
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [unsupported_media_type]}}
    RangeNotSatisfiable:
      description: No requested range lies within the output
      headers:
        Content-Range: {$ref: '#/components/headers/ContentRangeUnsatisfied'}
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [range_not_satisfiable]}}
    QueueFull:
      description: --max-queue jobs are queued
      headers:
        Retry-After: {$ref: '#/components/headers/RetryAfter'}
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [queue_full]}}
    HeadersTooLarge:
      description: A request head over 64 KiB or a header line over 8 KiB
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [headers_too_large]}}
    Internal:
      description: A bug; the detail says what
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [internal]}}
    Unavailable:
      description: "busy: as many bodies are being read as the server takes at once (submissions only); too_many_connections: over 4096 connections wait for their heads"
      headers:
        Retry-After: {$ref: '#/components/headers/RetryAfter'}
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [busy, too_many_connections]}}
    VersionNotSupported:
      description: A request line with a version other than HTTP/1.0 or 1.1
      content:
        application/json:
          schema:
            allOf:
              - $ref: '#/components/schemas/Error'
              - properties: {error: {enum: [http_version_not_supported]}}
paths:
  /v1/jobs:
    post:
      operationId: submitJob
      summary: Submit a job
      parameters:
        - name: Idempotency-Key
          in: header
          description: "a retry with the same key and body returns the first job (200); the same key with another body is 409"
          schema: {type: string, maxLength: 255}
      requestBody:
        required: true
        content:
          application/json:
            schema: {type: object, description: a render spec naming a builtin field (docs/spec.md)}
          multipart/form-data:
            schema:
              type: object
              required: [spec]
              properties:
                spec: {type: string, description: the render spec (JSON)}
                field: {type: string, format: binary, description: "the field file, read by its extension: .vtk, .vti, .vtr, .vts, .vtu, .nrrd (attached data) or .vec; .vtm and .pvt* (which name other files) are refused"}
                series: {type: array, items: {type: string, format: binary}, description: "a time series' files, one part each, named by their plain file names as the spec's field.series names them (a glob, a list or an uploaded .pvd); not with field"}
            encoding:
              spec: {contentType: application/json}
      responses:
        "202":
          description: Queued
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}
        "200":
          description: The job an earlier request with this Idempotency-Key and body made
          headers:
            Location: {$ref: '#/components/headers/Location'}
          content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "415": {$ref: '#/components/responses/UnsupportedMediaType'}
        "429": {$ref: '#/components/responses/QueueFull'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
    get:
      operationId: listJobs
      summary: List jobs in submission order (without their reports)
      parameters:
        - {name: state, in: query, schema: {type: string, enum: [queued, running, succeeded, failed, cancelled]}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: page_token, in: query, description: "a next_page_token this server gave", schema: {type: string}}
      responses:
        "200": {description: A page of jobs, content: {application/json: {schema: {$ref: '#/components/schemas/JobList'}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /v1/jobs/{id}:
    parameters: [{$ref: '#/components/parameters/id'}]
    get:
      operationId: getJob
      summary: "A job's status (and its report once it succeeded)"
      responses:
        "200": {$ref: '#/components/responses/Job'}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
    delete:
      operationId: cancelJob
      summary: Cancel a job
      responses:
        "200": {description: "Cancelled now (it was queued; only for the request that cancelled it)", content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "202": {description: "Asked to stop (it is running; however often it is asked): poll until cancelled", content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /v1/jobs/{id}/frames:
    parameters: [{$ref: '#/components/parameters/id'}]
    get:
      operationId: listFrames
      summary: The frames of a succeeded job
      responses:
        "200": {description: The frames, content: {application/json: {schema: {$ref: '#/components/schemas/FrameList'}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /v1/jobs/{id}/frames/{n}:
    parameters:
      - {$ref: '#/components/parameters/id'}
      - {$ref: '#/components/parameters/n'}
      - {$ref: '#/components/parameters/format'}
      - {$ref: '#/components/parameters/IfNoneMatch'}
      - {$ref: '#/components/parameters/Range'}
      - {$ref: '#/components/parameters/IfRange'}
    get:
      operationId: getFrame
      summary: One frame
      responses:
        "200": {$ref: '#/components/responses/Frame'}
        "206": {$ref: '#/components/responses/FramePart'}
        "304": {$ref: '#/components/responses/NotModified'}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "416": {$ref: '#/components/responses/RangeNotSatisfiable'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /v1/jobs/{id}/artifacts/{name}:
    parameters:
      - {$ref: '#/components/parameters/id'}
      - {$ref: '#/components/parameters/name'}
      - {$ref: '#/components/parameters/IfNoneMatch'}
      - {$ref: '#/components/parameters/Range'}
      - {$ref: '#/components/parameters/IfRange'}
    get:
      operationId: getArtifact
      summary: "A file the job wrote, by its name in the report's files (report.json, lines.vtk, coherence.vti, trace.vti, frames/..., video.mp4 or video.webm); Range requests let a browser seek in a video"
      responses:
        "200": {$ref: '#/components/responses/Artifact'}
        "206": {$ref: '#/components/responses/ArtifactPart'}
        "304": {$ref: '#/components/responses/NotModified'}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "416": {$ref: '#/components/responses/RangeNotSatisfiable'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /v1/jobs/{id}/archive:
    parameters:
      - {$ref: '#/components/parameters/id'}
      - {$ref: '#/components/parameters/IfNoneMatch'}
      - {$ref: '#/components/parameters/Range'}
      - {$ref: '#/components/parameters/IfRange'}
    get:
      operationId: getArchive
      summary: Every output as one ustar archive
      responses:
        "200": {$ref: '#/components/responses/Archive'}
        "206": {$ref: '#/components/responses/ArchivePart'}
        "304": {$ref: '#/components/responses/NotModified'}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "404": {$ref: '#/components/responses/NotFound'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "409": {$ref: '#/components/responses/Conflict'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "416": {$ref: '#/components/responses/RangeNotSatisfiable'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /healthz:
    get:
      operationId: getHealth
      summary: Liveness (no token needed)
      security: []
      responses:
        "200": {description: Serving, content: {application/json: {schema: {$ref: '#/components/schemas/Health'}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /readyz:
    get:
      operationId: getReadiness
      summary: "Readiness: every worker has tried its GL context and one has one (no token needed)"
      security: []
      responses:
        "200": {description: Ready, content: {application/json: {schema: {$ref: '#/components/schemas/Readiness'}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503":
          # Not the shared Unavailable: the readiness body, or the connection layer's Error.
          description: "Not ready (workers starting, or none has GL); or too_many_connections, with Retry-After"
          headers:
            Retry-After: {description: with too_many_connections only, schema: {type: integer, minimum: 1}}
          content:
            application/json:
              schema:
                oneOf:
                  - $ref: '#/components/schemas/Readiness'
                  - allOf:
                      - $ref: '#/components/schemas/Error'
                      - properties: {error: {enum: [too_many_connections]}}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
  /metrics:
    get:
      operationId: getMetrics
      summary: Prometheus metrics
      responses:
        "200": {description: Text exposition format 0.0.4, content: {text/plain: {schema: {type: string}}}}
        "400": {$ref: '#/components/responses/BadRequest'}
        "401": {$ref: '#/components/responses/Unauthorized'}
        "408": {$ref: '#/components/responses/RequestTimeout'}
        "411": {$ref: '#/components/responses/LengthRequired'}
        "413": {$ref: '#/components/responses/TooLarge'}
        "414": {$ref: '#/components/responses/UriTooLong'}
        "431": {$ref: '#/components/responses/HeadersTooLarge'}
        "500": {$ref: '#/components/responses/Internal'}
        "503": {$ref: '#/components/responses/Unavailable'}
        "505": {$ref: '#/components/responses/VersionNotSupported'}
