openapi: 3.0.3
info:
  title: tracevol job server
  version: "1"
  description: >
    Render jobs for 3D flow fields (docs/api.md). A job is a render spec (docs/spec.md) and,
    unless the spec names a builtin field, an uploaded field file.
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    id:
      name: id
      in: path
      required: true
      schema: {type: string, format: uuid}
  schemas:
    Error:
      type: object
      required: [error, detail]
      properties:
        error: {type: string, example: bad_spec}
        detail: {type: string}
        pointer: {type: string, description: JSON pointer of the first bad key, example: /views/0/thickness}
        errors:
          type: array
          items:
            type: object
            properties:
              pointer: {type: string}
              message: {type: string}
        retry_after_s: {type: number}
    Job:
      type: object
      required: [id, url, state, progress, created, attempts]
      properties:
        id: {type: string, format: uuid}
        url: {type: string}
        state: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        stage:
          type: string
          nullable: true
          enum: [field, lines, coherence, trace_volume, normals, frames, outputs]
        progress: {type: number, minimum: 0, maximum: 1, description: of the current stage}
        created: {type: string, format: date-time}
        started: {type: string, format: date-time, nullable: true}
        finished: {type: string, format: date-time, nullable: true}
        attempts: {type: integer, description: runs started (a restart after a crash counts)}
        upload_bytes: {type: integer}
        cancel_requested: {type: boolean}
        error: {$ref: '#/components/schemas/Error'}
        links:
          type: object
          properties:
            frames: {type: string}
            archive: {type: string}
            report: {type: string}
        report: {type: object, description: report.json of a succeeded job (not in listings)}
    JobList:
      type: object
      properties:
        jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
        next_page_token: {type: string, nullable: true}
    FrameList:
      type: object
      properties:
        id: {type: string}
        frames:
          type: array
          items:
            type: object
            properties:
              index: {type: integer}
              format: {type: string, enum: [png, exr]}
              name: {type: string}
              url: {type: string}
              content_type: {type: string}
              bytes: {type: integer}
              etag: {type: string}
  responses:
    Error400: {description: Bad spec, field or query, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
    Error401: {description: No or wrong bearer token, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
    Error404: {description: No such job or file, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
    Error409: {description: Conflicts with the job's state, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
    File:
      description: The file
      headers:
        ETag: {schema: {type: string}}
      content:
        image/png: {schema: {type: string, format: binary}}
        image/x-exr: {schema: {type: string, format: binary}}
        application/octet-stream: {schema: {type: string, format: binary}}
paths:
  /v1/jobs:
    post:
      summary: Submit a job
      parameters:
        - name: Idempotency-Key
          in: header
          schema: {type: string, maxLength: 255}
      requestBody:
        required: true
        content:
          application/json:
            schema: {type: object, description: a render spec naming a builtin field}
          multipart/form-data:
            schema:
              type: object
              required: [spec]
              properties:
                spec: {type: string, description: the render spec (JSON)}
                field: {type: string, format: binary, description: .vtk, .vti, .nrrd or .vec}
      responses:
        "202":
          description: Queued
          headers:
            Location: {schema: {type: string}}
          content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}
        "200": {description: The job an earlier request with this Idempotency-Key made, content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "400": {$ref: '#/components/responses/Error400'}
        "401": {$ref: '#/components/responses/Error401'}
        "409": {$ref: '#/components/responses/Error409'}
        "413": {description: Upload, field or job too large, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        "415": {description: Neither JSON nor multipart, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        "429":
          description: Queue full
          headers:
            Retry-After: {schema: {type: integer}}
          content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}
    get:
      summary: List jobs
      parameters:
        - {name: state, in: query, schema: {type: string, enum: [queued, running, succeeded, failed, cancelled]}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: page_token, in: query, schema: {type: string}}
      responses:
        "200": {description: A page of jobs, content: {application/json: {schema: {$ref: '#/components/schemas/JobList'}}}}
        "400": {$ref: '#/components/responses/Error400'}
        "401": {$ref: '#/components/responses/Error401'}
  /v1/jobs/{id}:
    parameters: [{$ref: '#/components/parameters/id'}]
    get:
      summary: A job's status (and report when it succeeded)
      responses:
        "200": {description: The job, content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "404": {$ref: '#/components/responses/Error404'}
    delete:
      summary: Cancel a job
      responses:
        "200": {description: Cancelled (it was queued), content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "202": {description: Asked to stop (it is running), content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        "404": {$ref: '#/components/responses/Error404'}
        "409": {$ref: '#/components/responses/Error409'}
  /v1/jobs/{id}/frames:
    parameters: [{$ref: '#/components/parameters/id'}]
    get:
      summary: The frames of a succeeded job
      responses:
        "200": {description: Frame list, content: {application/json: {schema: {$ref: '#/components/schemas/FrameList'}}}}
        "404": {$ref: '#/components/responses/Error404'}
        "409": {$ref: '#/components/responses/Error409'}
  /v1/jobs/{id}/frames/{n}:
    parameters:
      - {$ref: '#/components/parameters/id'}
      - {name: n, in: path, required: true, schema: {type: integer, minimum: 0}}
      - {name: format, in: query, schema: {type: string, enum: [png, exr]}}
      - {name: If-None-Match, in: header, schema: {type: string}}
    get:
      summary: One frame
      responses:
        "200": {$ref: '#/components/responses/File'}
        "304": {description: Not modified}
        "404": {$ref: '#/components/responses/Error404'}
        "409": {$ref: '#/components/responses/Error409'}
  /v1/jobs/{id}/artifacts/{name}:
    parameters:
      - {$ref: '#/components/parameters/id'}
      - {name: name, in: path, required: true, schema: {type: string}, example: report.json}
    get:
      summary: A file the job wrote (as named in its report)
      responses:
        "200": {$ref: '#/components/responses/File'}
        "304": {description: Not modified}
        "404": {$ref: '#/components/responses/Error404'}
        "409": {$ref: '#/components/responses/Error409'}
  /v1/jobs/{id}/archive:
    parameters: [{$ref: '#/components/parameters/id'}]
    get:
      summary: Every output as one ustar archive
      responses:
        "200": {description: The archive, content: {application/x-tar: {schema: {type: string, format: binary}}}}
        "404": {$ref: '#/components/responses/Error404'}
        "409": {$ref: '#/components/responses/Error409'}
  /healthz:
    get:
      summary: Liveness
      security: []
      responses:
        "200": {description: Serving}
  /readyz:
    get:
      summary: Readiness (a GL backend is usable)
      security: []
      responses:
        "200": {description: Ready}
        "503": {description: Not ready (workers starting, or no GL)}
  /metrics:
    get:
      summary: Prometheus metrics
      responses:
        "200": {description: Text exposition format 0.0.4, content: {text/plain: {schema: {type: string}}}}
