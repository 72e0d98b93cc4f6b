#!/usr/bin/python3
"""docs/openapi.yaml against the OpenAPI 3.0 specification and against the real server.

  openapi_check.py static OPENAPI.yaml
  openapi_check.py live OPENAPI.yaml --binary TRACEVOL --vtk FIELD.vtk

static: strict YAML (duplicate keys are errors), the official OAS 3.0 JSON Schema (Draft 4),
then what that schema cannot see: every $ref resolves, every {param} of a path is declared as
a path parameter (and no other), operationIds are unique, nullable enums list null, 401 is
documented exactly where a token is wanted, and the headers clients rely on are required.
live: starts `tracevol serve` (port 0, a scratch data folder and token, small limits), drives
every operation into every status it can provoke, and checks each answer against the document:
the status is documented, the Content-Type is one documented for it, a JSON body validates
against its schema (OAS 3.0 schemas translated to JSON Schema) and required headers are there.
Debian packages only: python3-yaml, python3-jsonschema, openapi-specification (docker/deps.txt).
"""
import argparse
import copy
import json
import os
import re
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid

try:
    import jsonschema
    import yaml
except ImportError as e:  # run by /usr/bin/python3; a pyenv python lacks Debian's modules
    sys.exit(f"openapi_check: {e}: install python3-yaml and python3-jsonschema "
             "(docker/deps.txt, role test) and run with /usr/bin/python3")

OAS_SCHEMA = "/usr/share/openapi-specification/schemas/v3.0/schema.json"
METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


# ---------------------------------------------------------------------------------------------
# Loading and the static checks

class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last)."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping", node.start_mark,
                f"duplicate key {key!r} (first at line {seen[key] + 1})", key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_document(path):
    with open(path, encoding="utf-8") as f:
        return yaml.load(f, Loader=StrictLoader)


def pointer_of(path_items):
    return "/" + "/".join(str(p).replace("~", "~0").replace("/", "~1") for p in path_items)


def resolve_pointer(doc, ref):
    """The node a local $ref ("#/a/b") names; KeyError when there is none."""
    if not ref.startswith("#/"):
        raise KeyError(f"{ref}: only local references (#/...) are used here")
    node = doc
    for part in ref[2:].split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        if isinstance(node, list):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            raise KeyError(ref)
    return node


def deref(doc, node):
    seen = set()
    while isinstance(node, dict) and "$ref" in node:
        if node["$ref"] in seen:
            raise KeyError(f"{node['$ref']}: a reference cycle")
        seen.add(node["$ref"])
        node = resolve_pointer(doc, node["$ref"])
    return node


def walk(node, path=()):
    yield path, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from walk(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk(v, path + (i,))


def operations(doc):
    """(path, method, operation, parameters) for every operation, path-level parameters merged."""
    for path, item in doc.get("paths", {}).items():
        shared = [deref(doc, p) for p in item.get("parameters", [])]
        for method in METHODS:
            if method in item:
                op = item[method]
                own = [deref(doc, p) for p in op.get("parameters", [])]
                merged = {(p["name"], p["in"]): p for p in shared}
                merged.update({(p["name"], p["in"]): p for p in own})
                yield path, method, op, list(merged.values())


def static_problems(doc, oas_schema_path):
    problems = []
    for path, node in walk(doc):
        # `{description: a, b}` reads as {description: a, "b": null}: valid YAML, and valid
        # OpenAPI where any key goes (x- extensions, examples)
        if node is None and path and isinstance(path[-1], str) and path[-1] not in (
                "example", "default"):
            problems.append(f"{pointer_of(path)}: a key without a value (a bare comma in a "
                            "one-line {...}? quote the text)")
    with open(oas_schema_path, encoding="utf-8") as f:
        oas = json.load(f)
    validator = jsonschema.Draft4Validator(oas)
    for e in sorted(validator.iter_errors(doc), key=lambda e: list(map(str, e.absolute_path))):
        message = e.message.replace(repr(e.instance), "this")  # not the whole object again
        problems.append(f"{pointer_of(e.absolute_path)}: not valid OpenAPI 3.0: {message[:300]}")
    if problems:
        return problems  # the rest assumes the document's shape

    for path, node in walk(doc):
        if isinstance(node, dict) and "$ref" in node:
            try:
                resolve_pointer(doc, node["$ref"])
            except (KeyError, ValueError, IndexError):
                problems.append(f"{pointer_of(path)}: $ref {node['$ref']} resolves to nothing")
        if isinstance(node, dict) and isinstance(node.get("pattern"), str):
            try:
                re.compile(node["pattern"])
            except re.error as e:
                problems.append(f"{pointer_of(path)}/pattern: not a regular expression: {e}")
        if isinstance(node, dict) and node.get("nullable") is True and "enum" in node:
            if None not in node["enum"]:
                problems.append(f"{pointer_of(path)}: nullable with an enum that does not list "
                                "null: null is not allowed (OAS 3.0.3)")
    if problems:
        return problems

    ids = {}
    global_security = doc.get("security", [])
    for path, method, op, params in operations(doc):
        where = f"{method.upper()} {path}"
        templated = set(re.findall(r"{([^}]+)}", path))
        declared = {p["name"] for p in params if p["in"] == "path"}
        for name in sorted(templated - declared):
            problems.append(f"{where}: {{{name}}} is not declared as a path parameter")
        for name in sorted(declared - templated):
            problems.append(f"{where}: path parameter {name} is not in the path")
        op_id = op.get("operationId")
        if not op_id:
            problems.append(f"{where}: no operationId")
        elif op_id in ids:
            problems.append(f"{where}: operationId {op_id} is also {ids[op_id]}'s")
        else:
            ids[op_id] = where
        responses = {code: deref(doc, r) for code, r in op["responses"].items()}
        secured = any(req for req in op.get("security", global_security))
        if secured and "401" not in responses:
            problems.append(f"{where}: wants a token but documents no 401")
        if not secured and "401" in responses:
            problems.append(f"{where}: wants no token but documents 401")
        wanted = {"401": ["WWW-Authenticate"], "206": ["Content-Range"],
                  "416": ["Content-Range"], "429": ["Retry-After"], "503": ["Retry-After"]}
        if "206" in responses:  # a file: validators on every answer that carries one
            for code in ("200", "206", "304"):
                wanted[code] = wanted.get(code, []) + ["ETag"]
        for code, names in wanted.items():
            if code not in responses:
                continue
            headers = {k.lower(): deref(doc, h) for k, h in
                       responses[code].get("headers", {}).items()}
            for name in names:
                h = headers.get(name.lower())
                # readyz's 503 is a readiness body too, which comes without Retry-After
                optional_ok = code == "503" and op_id == "getReadiness"
                if h is None or (not h.get("required") and not optional_ok):
                    problems.append(f"{where} {code}: header {name} is not documented as "
                                    "required")
        for code, r in responses.items():
            for media, m in r.get("content", {}).items():
                if "json" in media and "schema" not in m:
                    problems.append(f"{where} {code} {media}: no schema")
    return problems


# ---------------------------------------------------------------------------------------------
# OAS 3.0 schema -> JSON Schema (Draft 4)

OAS_ONLY = {"nullable", "example", "discriminator", "readOnly", "writeOnly", "xml",
            "externalDocs", "deprecated"}


def json_schema(doc, schema, stack=()):
    """A Draft 4 schema with the $refs inlined and `nullable: true` as a "null" type."""
    if isinstance(schema, dict) and "$ref" in schema:
        ref = schema["$ref"]
        if ref in stack:
            raise ValueError(f"recursive schema {ref}")
        return json_schema(doc, resolve_pointer(doc, ref), stack + (ref,))
    out = {}
    for k, v in schema.items():
        if k in OAS_ONLY:
            continue
        if k == "properties":
            out[k] = {name: json_schema(doc, s, stack) for name, s in v.items()}
        elif k in ("items", "not") or (k == "additionalProperties" and isinstance(v, dict)):
            out[k] = json_schema(doc, v, stack)
        elif k in ("allOf", "oneOf", "anyOf"):
            out[k] = [json_schema(doc, s, stack) for s in v]
        else:
            out[k] = copy.deepcopy(v)
    if schema.get("nullable") is True and "type" in out:
        out["type"] = [out["type"], "null"]  # an enum still has to list null itself
    return out


FORMATS = jsonschema.FormatChecker(formats=())


@FORMATS.checks("uuid")
def _is_uuid(value):
    return not isinstance(value, str) or bool(
        re.fullmatch(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", value))


@FORMATS.checks("date-time")
def _is_date_time(value):
    return not isinstance(value, str) or bool(re.fullmatch(
        r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)", value))


def schema_errors(doc, schema, instance):
    v = jsonschema.Draft4Validator(json_schema(doc, schema), format_checker=FORMATS)
    out = []
    for e in sorted(v.iter_errors(instance), key=lambda e: list(map(str, e.absolute_path))):
        # oneOf/allOf failures: name the innermost reasons, not only "is not valid under"
        reasons = [c.message for c in e.context][:3] if e.context else []
        out.append(f"{pointer_of(e.absolute_path)}: {e.message[:200]}"
                   + (f" ({'; '.join(r[:120] for r in reasons)})" if reasons else ""))
    return out


def self_test(doc, oas_schema_path):
    """Breaks copies of the document the ways it was or could be broken; each must be caught."""
    def at(d, *keys):
        for k in keys:
            d = d[k]
        return d

    def mutated(change):
        d = copy.deepcopy(doc)
        change(d)
        return d

    jobs, job_schema = "/v1/jobs", ("components", "schemas", "Job", "properties")
    cases = {
        "a comma in a one-line mapping": lambda d: at(d, "components", "responses").update(
            BadRequest={"description": "Bad spec", "field or query": None}),
        "a comma in an extension": lambda d: d["info"].update({"x-note": {"a": 1, "b": None}}),
        "a $ref to nothing": lambda d: at(d, "paths", jobs, "get", "responses").update(
            {"400": {"$ref": "#/components/responses/Nope"}}),
        "a nullable enum without null": lambda d: at(d, *job_schema, "stage", "enum").remove(None),
        "an undeclared path parameter": lambda d: at(d, "paths").update(
            {"/v1/jobs/{id}/archive/{part}": at(d, "paths", "/v1/jobs/{id}/archive")}),
        "a repeated operationId": lambda d: at(d, "paths", "/metrics", "get").update(
            operationId="getJob"),
        "a secured route without 401": lambda d: at(d, "paths", "/metrics", "get",
                                                    "responses").pop("401"),
        "Retry-After not required": lambda d: at(d, "components", "headers",
                                                 "RetryAfter").pop("required"),
    }
    failures = [name for name, change in cases.items()
                if not static_problems(mutated(change), oas_schema_path)]
    try:
        yaml.load("a: 1\na: 2\n", Loader=StrictLoader)
        failures.append("a duplicate key")
    except yaml.YAMLError:
        pass
    queued = {"id": str(uuid.uuid4()), "url": "/v1/jobs/x", "state": "queued", "stage": None,
              "progress": 0, "created": "2026-01-02T03:04:05.678Z", "started": None,
              "finished": None, "attempts": 0, "upload_bytes": 0}
    if schema_errors(doc, {"$ref": "#/components/schemas/Job"}, queued):
        failures.append("a queued job (stage null) is refused by the Job schema")
    no_null = mutated(lambda d: at(d, *job_schema, "stage", "enum").remove(None))
    if not schema_errors(no_null, {"$ref": "#/components/schemas/Job"}, queued):
        failures.append("stage null passes an enum without null")
    if not schema_errors(doc, {"$ref": "#/components/schemas/Job"}, dict(queued, extra=1)):
        failures.append("a Job with an undocumented key passes")
    return len(cases) + 4, failures


# ---------------------------------------------------------------------------------------------
# A small HTTP/1.1 client over raw sockets: it sends what it is given (malformed heads too),
# keeps going when the server stops reading an upload, and reads one response.

class Response:
    def __init__(self, status, headers, body):
        self.status, self.headers, self.body = status, headers, body

    def header(self, name):
        return self.headers.get(name.lower())

    def json(self):
        return json.loads(self.body.decode("utf-8"), parse_constant=_no_constant)


def _no_constant(name):
    raise ValueError(f"{name} is not JSON")


def recv_response(sock, head_request=False, data=b""):
    """One response from sock; `data`: bytes of it already read."""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(65536)
        if not chunk:
            break
        data += chunk
    if b"\r\n\r\n" not in data:
        raise ConnectionError(f"no whole response head (got {data[:200]!r})")
    head, body = data.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    m = re.fullmatch(r"HTTP/1\.[01] (\d{3})(?: .*)?", lines[0])
    if not m:
        raise ConnectionError(f"bad status line {lines[0]!r}")
    status = int(m.group(1))
    headers = {}
    for line in lines[1:]:
        name, _, value = line.partition(":")
        key = name.strip().lower()
        if key in headers:  # one value each is all this server sends
            raise ConnectionError(f"header {name} appears twice")
        headers[key] = value.strip()
    if head_request or status == 304 or status < 200:
        return Response(status, headers, b"")
    if "content-length" in headers:
        n = int(headers["content-length"])
        while len(body) < n:
            chunk = sock.recv(65536)
            if not chunk:
                raise ConnectionError(f"body cut at {len(body)} of {n} bytes")
            body += chunk
        return Response(status, headers, body[:n])
    while True:  # no length: until the server closes
        chunk = sock.recv(65536)
        if not chunk:
            return Response(status, headers, body)
        body += chunk


class Client:
    def __init__(self, port, token):
        self.port, self.token = port, token

    def connect(self, timeout=20):
        return socket.create_connection(("127.0.0.1", self.port), timeout=timeout)

    def raw(self, data, timeout=20):
        with self.connect(timeout) as s:
            try:
                s.sendall(data)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the server answered before reading everything (413): read that
            return recv_response(s, head_request=data.startswith(b"HEAD "))

    def request(self, method, target, body=b"", headers=None, token=True):
        h = {"Host": f"127.0.0.1:{self.port}", "Connection": "close"}
        if token is True and self.token:
            h["Authorization"] = f"Bearer {self.token}"
        elif isinstance(token, str):
            h["Authorization"] = token
        h.update(headers or {})
        if body or method in ("POST", "PUT", "PATCH"):
            h["Content-Length"] = str(len(body))
        head = f"{method} {target} HTTP/1.1\r\n" + "".join(f"{k}: {v}\r\n" for k, v in h.items())
        return self.raw(head.encode("latin-1") + b"\r\n" + body)


def multipart(parts):
    """parts: (name, filename or None, content type, bytes) -> (body, Content-Type)."""
    boundary = "tracevol" + secrets.token_hex(12)
    out = b""
    for name, filename, ctype, data in parts:
        disp = f'form-data; name="{name}"' + (f'; filename="{filename}"' if filename else "")
        out += (f"--{boundary}\r\nContent-Disposition: {disp}\r\n"
                f"Content-Type: {ctype}\r\n\r\n").encode() + data + b"\r\n"
    return out + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


# ---------------------------------------------------------------------------------------------
# Checking answers against the document

class Checker:
    def __init__(self, doc):
        self.doc = doc
        self.ops = {op["operationId"]: (path, method, op) for path, method, op, _ in
                    operations(doc)}
        self.mismatches = []
        self.seen = {op_id: set() for op_id in self.ops}
        self.checks = 0
        self.t0 = time.monotonic()

    def stamp(self):
        return f"{time.monotonic() - self.t0:5.1f}s"

    def fail(self, label, why):
        self.mismatches.append(f"{label}: {why}")
        print(f"{self.stamp()} FAIL {label}: {why}", flush=True)

    def check(self, label, op_id, target, r, expect=None):
        """Checks response r of operation op_id (requested at `target`); returns r."""
        self.checks += 1
        path, method, op = self.ops[op_id]
        label = f"{method.upper()} {target.split('?')[0][:80]} -> {r.status} ({label})"
        problems = []
        pattern = "^" + re.sub(r"\\{[^}]+\\}", "[^?]+", re.escape(path)) + "(\\?.*)?$"
        if not re.match(pattern, target):
            problems.append(f"the request does not match {path}")
        if expect is not None and r.status != expect:
            problems.append(f"expected status {expect}, got {r.status}: {r.body[:300]!r}")
        self.seen[op_id].add(r.status)
        responses = op["responses"]
        key = next((k for k in (str(r.status), f"{str(r.status)[0]}XX", "default")
                    if k in responses), None)
        if key is None:
            problems.append(f"status {r.status} is not documented for {op_id}")
        else:
            problems += self.response_problems(deref(self.doc, responses[key]), r)
        for p in problems:
            self.fail(label, p)
        if not problems:
            print(f"{self.stamp()} ok   {label}", flush=True)
        return r

    def response_problems(self, resp, r):
        problems = []
        content = {m.split(";")[0].strip().lower(): v
                   for m, v in resp.get("content", {}).items()}
        ctype = r.header("content-type")
        media = ctype.split(";")[0].strip().lower() if ctype else None
        body_json = None
        if not content:
            if r.body:
                problems.append(f"a body ({len(r.body)} bytes, {ctype}) where the document "
                                "has none")
        elif media is None:
            problems.append("no Content-Type")
        elif media not in content and f"{media.split('/')[0]}/*" not in content:
            problems.append(f"Content-Type {ctype} is not one of {sorted(content)}")
        else:
            schema = content.get(media, content.get(f"{media.split('/')[0]}/*")).get("schema")
            if (media == "application/json" or media.endswith("+json")) and r.status != 206:
                try:
                    body_json = r.json()
                except ValueError as e:
                    problems.append(f"the body is not JSON: {e}")
                else:
                    if schema is not None:
                        problems += [f"body {e}" for e in
                                     schema_errors(self.doc, schema, body_json)]
        for name, h in resp.get("headers", {}).items():
            h = deref(self.doc, h)
            value = r.header(name)
            if value is None:
                if h.get("required"):
                    problems.append(f"no {name} header")
                continue
            schema = h.get("schema", {})
            instance = value
            if deref(self.doc, schema).get("type") == "integer":
                try:
                    instance = int(value)
                except ValueError:
                    problems.append(f"{name}: {value!r} is not an integer")
                    continue
            problems += [f"header {name} {value!r}: {e}" for e in
                         schema_errors(self.doc, schema, instance)]
        # Not expressible in OAS 3.0 (a header required for one body of a oneOf only).
        if (r.status == 503 and isinstance(body_json, dict) and "error" in body_json
                and r.header("retry-after") is None):
            problems.append("a 503 error without Retry-After")
        return problems

    def check_no_route(self, label, target, r):
        """A path that is no route: 404 with the shared NotFound answer."""
        self.checks += 1
        label = f"GET {target} -> {r.status} ({label})"
        problems = [] if r.status == 404 else [f"expected 404, got {r.status}"]
        problems += self.response_problems(
            deref(self.doc, {"$ref": "#/components/responses/NotFound"}), r)
        for p in problems:
            self.fail(label, p)
        if not problems:
            print(f"{self.stamp()} ok   {label}", flush=True)


# ---------------------------------------------------------------------------------------------
# The live run

def spec(frames=2, **output):
    out = {"width": 64, "height": 48}
    out.update(output)
    volumes = {"trace": 32}
    if output.get("coherence_vti"):  # a volume nothing uses is a spec error
        volumes["coherence"] = 16
    return json.dumps({
        "version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.3], [0.7, 0.5, 0.6]]},
        "volumes": volumes,
        "views": [{"mode": "trace", "appearance": "strips", "thickness": 0.04}],
        "animation": {"frames": frames, "orbit_deg_per_frame": 1},
        "output": out}).encode()


FULL_SPEC = spec(2, exr=True, lines_vtk=True, trace_vti=True, coherence_vti=True,
                 video={"format": "mp4", "fps": 12})
LONG_SPEC = spec(5000)  # runs for minutes unless cancelled
QUEUED_SPEC = spec(1)
UPLOAD_SPEC = json.dumps({"version": 1, "field": "uploaded.vtk",
                          "lines": {"source": "automatic", "max_lines": 3},
                          "output": {"png": False, "lines_vtk": True}}).encode()


class Deadline(Exception):
    pass


def live(doc, args):
    ck = Checker(doc)
    token = secrets.token_hex(16)
    with tempfile.TemporaryDirectory(prefix="tracevol_openapi_") as tmp:
        token_file = os.path.join(tmp, "token")
        with open(os.open(token_file, os.O_WRONLY | os.O_CREAT, 0o600), "w") as f:
            f.write(token + "\n")
        port_file = os.path.join(tmp, "port")
        log_path = os.path.join(tmp, "server.log")
        cmd = [os.path.abspath(args.binary), "serve", "--port", "0", "--port-file", port_file,
               "--data-dir", os.path.join(tmp, "data"), "--token-file", token_file,
               "--workers", "1", "--max-upload", "64K", "--max-queue", "2",
               "--job-memory", "256M", "--http-threads", "2", "--header-timeout", "1",
               "--io-timeout", "1"]
        print("starting: " + " ".join(cmd), flush=True)
        with open(log_path, "wb") as log:
            server = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

        def on_alarm(signum, frame):
            raise Deadline(f"the live check ran past {args.time_limit} s")
        signal.signal(signal.SIGALRM, on_alarm)
        signal.alarm(args.time_limit)
        try:
            t0 = time.monotonic()
            while not os.path.exists(port_file):
                if server.poll() is not None:
                    raise RuntimeError(f"the server exited with {server.returncode}")
                if time.monotonic() - t0 > 30:
                    raise RuntimeError("no port file after 30 s")
                time.sleep(0.02)
            with open(port_file) as f:
                port = int(f.read())
            exercise(ck, Client(port, token), args)
        except Exception as e:  # noqa: BLE001 -- reported as a mismatch, then the server stops
            ck.fail("live run", f"{type(e).__name__}: {e}")
        finally:
            signal.alarm(0)
            server.terminate()
            try:
                if server.wait(10) != 0:
                    ck.fail("SIGTERM", f"the server exited with status {server.returncode}")
            except subprocess.TimeoutExpired:
                ck.fail("SIGTERM", "the server did not stop within 10 s")
                server.kill()
                server.wait()
        if ck.mismatches:
            with open(log_path, errors="replace") as f:
                print("server log (last 40 lines):\n" + "".join(f.readlines()[-40:]))
    never = sorted(op for op, statuses in ck.seen.items() if not statuses)
    for op in never:
        ck.mismatches.append(f"{op}: never exercised")
    print("\ncoverage (status: exercised, -: documented only):")
    for op_id, (path, method, op) in ck.ops.items():
        documented = sorted(op["responses"])
        seen = ck.seen[op_id]
        marks = " ".join(c if c.isdigit() and int(c) in seen else f"-{c}" for c in documented)
        extra = sorted(str(s) for s in seen if str(s) not in op["responses"])
        print(f"  {op_id:13} {method.upper():6} {path:32} {marks}"
              + (f"  undocumented: {' '.join(extra)}" if extra else ""))
    return ck


def wait_job(ck, c, job_id, states, timeout, label):
    t0 = time.monotonic()
    while True:
        r = c.request("GET", f"/v1/jobs/{job_id}")
        j = r.json() if r.status == 200 else {}
        if j.get("state") in states:
            ck.check(f"{label}: {j['state']}", "getJob", f"/v1/jobs/{job_id}", r, 200)
            return j
        if time.monotonic() - t0 > timeout:
            raise RuntimeError(f"job {job_id} still {j.get('state')} after {timeout} s "
                               f"(wanted {sorted(states)})")
        time.sleep(0.05)


def exercise(ck, c, args):
    check = ck.check
    fake = str(uuid.uuid4())

    # Service routes: /healthz at once, /readyz until the workers have their GL contexts.
    check("no token needed", "getHealth", "/healthz",
          c.request("GET", "/healthz", token=False), 200)
    t0 = time.monotonic()
    while True:
        r = c.request("GET", "/readyz", token=False)
        if r.status == 200 or time.monotonic() - t0 > 30:
            check("no token needed", "getReadiness", "/readyz", r, 200)
            break
        check("workers starting", "getReadiness", "/readyz", r, 503)
        time.sleep(0.1)
    check("Prometheus text", "getMetrics", "/metrics", c.request("GET", "/metrics"), 200)

    # 401 on every operation that wants the token: none, a wrong one, another scheme.
    fill = {"id": fake, "n": "0", "name": "report.json"}
    for op_id, (path, method, op) in ck.ops.items():
        if not any(req for req in op.get("security", ck.doc.get("security", []))):
            continue
        target = re.sub(r"{([^}]+)}", lambda m: fill[m.group(1)], path)
        for label, tok in (("no token", False), ("wrong token", "Bearer " + "0" * 32),
                           ("Basic scheme", "Basic dXNlcjpwYXNz")):
            check(label, op_id, target, c.request(method.upper(), target, token=tok), 401)
    check("bearer in lower case", "listJobs", "/v1/jobs",
          c.request("GET", "/v1/jobs", token=f"bearer {c.token}"), 200)

    # A JSON submission with every output, run to the end.
    r = check("JSON spec", "submitJob", "/v1/jobs",
              c.request("POST", "/v1/jobs", FULL_SPEC, {"Content-Type": "application/json"}),
              202)
    job = r.json()["id"]
    if r.json().get("stage", "missing") is not None:
        ck.fail("submit", f"a queued job's stage is {r.json().get('stage')!r}, not null")
    wait_job(ck, c, job, {"succeeded", "failed"}, 60, "full job")

    # Multipart with an upload; Idempotency-Key replayed (200) and reused for another body.
    vtk = open(args.vtk, "rb").read()
    body, ctype = multipart([("spec", None, "application/json", UPLOAD_SPEC),
                             ("field", "wind.vtk", "application/octet-stream", vtk)])
    key = {"Content-Type": ctype, "Idempotency-Key": "openapi-" + secrets.token_hex(8)}
    r = check("multipart upload", "submitJob", "/v1/jobs",
              c.request("POST", "/v1/jobs", body, key), 202)
    upload_job = r.json()["id"]
    check("same Idempotency-Key and body", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", body, key), 200)
    other, octype = multipart([("spec", None, "application/json", UPLOAD_SPEC.replace(b"3", b"4")),
                               ("field", "wind.vtk", "application/octet-stream", vtk)])
    check("Idempotency-Key reused", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", other, dict(key, **{"Content-Type": octype})), 409)
    wait_job(ck, c, upload_job, {"succeeded", "failed"}, 60, "upload job")

    # Refused submissions.
    js = {"Content-Type": "application/json"}
    for label, data, want in (
            ("not JSON", b"{\"version\": ", 400),
            ("unknown key", b'{"version": 1, "colour": "red"}', 400),
            ("a file field without upload", b'{"version": 1, "field": "/etc/passwd.vtk"}', 400),
            ("memory estimate over --job-memory",
             b'{"version": 1, "field": "builtin:tornado:32", "volumes": {"trace": 1024}}', 413)):
        check(label, "submitJob", "/v1/jobs", c.request("POST", "/v1/jobs", data, js), want)
    check("Idempotency-Key over 255", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", FULL_SPEC, dict(js, **{"Idempotency-Key": "k" * 256})),
          400)
    for label, parts in (
            ("no spec part", [("field", "wind.vtk", "application/octet-stream", vtk)]),
            ("damaged field", [("spec", None, "application/json", UPLOAD_SPEC),
                               ("field", "wind.vtk", "application/octet-stream",
                                vtk[:len(vtk) // 2])]),
            ("unknown part", [("spec", None, "application/json", UPLOAD_SPEC),
                              ("extra", None, "text/plain", b"x")])):
        data, ct = multipart(parts)
        check(label, "submitJob", "/v1/jobs",
              c.request("POST", "/v1/jobs", data, {"Content-Type": ct}), 400)
    data, ct = multipart([("spec", None, "application/json", UPLOAD_SPEC),
                          ("field", "big.vtk", "application/octet-stream", b"#" * 100_000)])
    check("upload over --max-upload", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", data, {"Content-Type": ct}), 413)
    check("text/plain", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", b"hello", {"Content-Type": "text/plain"}), 415)
    check("application/jsonp", "submitJob", "/v1/jobs",
          c.request("POST", "/v1/jobs", FULL_SPEC, {"Content-Type": "application/jsonp"}), 415)

    # Listing: pages, filters, bad queries.
    r = check("first page", "listJobs", "/v1/jobs?limit=1",
              c.request("GET", "/v1/jobs?limit=1"), 200)
    token = r.json().get("next_page_token")
    if not token:
        ck.fail("listing", "no next_page_token with two jobs and limit=1")
    else:
        r = check("next page", "listJobs", "/v1/jobs?limit=1&page_token=" + token,
                  c.request("GET", f"/v1/jobs?limit=1&page_token={token}"), 200)
    r = check("by state", "listJobs", "/v1/jobs?state=succeeded&limit=1000",
              c.request("GET", "/v1/jobs?state=succeeded&limit=1000"), 200)
    if r.status == 200 and r.json().get("next_page_token") is not None:
        ck.fail("listing", "the last page has a next_page_token")
    for q in ("limit=0", "limit=1001", "limit=ten", "state=done", "page_token=abc"):
        check("bad query", "listJobs", "/v1/jobs?" + q, c.request("GET", "/v1/jobs?" + q), 400)

    # The succeeded job's outputs.
    base = f"/v1/jobs/{job}"
    r = check("succeeded, with report", "getJob", base, c.request("GET", base), 200)
    if r.status == 200 and not {"links", "report"} <= set(r.json()):
        ck.fail("status", "a succeeded job without links or report")
    check("frame list", "listFrames", base + "/frames", c.request("GET", base + "/frames"), 200)
    png = check("PNG frame", "getFrame", base + "/frames/0",
                c.request("GET", base + "/frames/0"), 200)
    check("EXR frame", "getFrame", base + "/frames/1?format=exr",
          c.request("GET", base + "/frames/1?format=exr"), 200)
    check("bad format", "getFrame", base + "/frames/0?format=tiff",
          c.request("GET", base + "/frames/0?format=tiff"), 400)
    check("no such frame", "getFrame", base + "/frames/99", c.request("GET", base + "/frames/99"),
          404)
    check("frame Range", "getFrame", base + "/frames/0",
          c.request("GET", base + "/frames/0", headers={"Range": "bytes=0-7"}), 206)
    check("frame Range past the end", "getFrame", base + "/frames/0",
          c.request("GET", base + "/frames/0", headers={"Range": "bytes=-0"}), 416)
    if png.header("etag"):
        check("frame If-None-Match", "getFrame", base + "/frames/0",
              c.request("GET", base + "/frames/0", headers={"If-None-Match": png.header("etag")}),
              304)
    full = {}
    for name, media in (("report.json", "application/json"), ("lines.vtk",
                        "application/octet-stream"), ("trace.vti", "application/xml"),
                        ("coherence.vti", "application/xml"),
                        ("frames/frame_0000.png", "image/png"),
                        ("frames/frame_0000.exr", "image/x-exr"), ("video.mp4", "video/mp4")):
        target = f"{base}/artifacts/{name}"
        r = check(name, "getArtifact", target, c.request("GET", target), 200)
        full[name] = r
        if r.status == 200 and (r.header("content-type") or "").split(";")[0] != media:
            ck.fail(name, f"Content-Type {r.header('content-type')}, not {media}")
    lines = full["lines.vtk"]
    target = f"{base}/artifacts/lines.vtk"
    for rng, first, last in (("bytes=0-9", 0, 9), ("bytes=-10", len(lines.body) - 10,
                                                   len(lines.body) - 1),
                             ("bytes=5-", 5, len(lines.body) - 1)):
        r = check(f"Range {rng}", "getArtifact", target,
                  c.request("GET", target, headers={"Range": rng}), 206)
        want = f"bytes {first}-{last}/{len(lines.body)}"
        if r.status == 206 and (r.header("content-range") != want
                                or r.body != lines.body[first:last + 1]):
            ck.fail(f"Range {rng}", f"Content-Range {r.header('content-range')} (want {want}) "
                    "or a body that is not that slice")
    # A video, as a browser seeks in it.
    video = full["video.mp4"].body
    r = check("video Range", "getArtifact", f"{base}/artifacts/video.mp4",
              c.request("GET", f"{base}/artifacts/video.mp4", headers={"Range": "bytes=32-95"}),
              206)
    if r.status == 206 and (r.header("content-range") != f"bytes 32-95/{len(video)}"
                            or r.body != video[32:96]):
        ck.fail("video Range", f"Content-Range {r.header('content-range')} or a body that is not "
                "bytes 32-95 of the video")
    r = check("Range past the end", "getArtifact", f"{base}/artifacts/trace.vti",
              c.request("GET", f"{base}/artifacts/trace.vti",
                        headers={"Range": "bytes=999999999-"}), 416)
    size = len(full["trace.vti"].body)
    if r.status == 416 and r.header("content-range") != f"bytes */{size}":
        ck.fail("416", f"Content-Range {r.header('content-range')}, not bytes */{size}")
    check("If-None-Match weak", "getArtifact", target,
          c.request("GET", target, headers={"If-None-Match": "W/" + (lines.header("etag") or "")}),
          304)
    check("If-Range with another ETag", "getArtifact", target,
          c.request("GET", target, headers={"Range": "bytes=0-9", "If-Range": '"other"'}), 200)
    check("no such artifact", "getArtifact", f"{base}/artifacts/nope.txt",
          c.request("GET", f"{base}/artifacts/nope.txt"), 404)
    r = check("archive", "getArchive", base + "/archive", c.request("GET", base + "/archive"), 200)
    if r.status == 200 and r.body[257:262] != b"ustar":
        ck.fail("archive", "not a ustar archive")
    check("archive Range", "getArchive", base + "/archive",
          c.request("GET", base + "/archive", headers={"Range": "bytes=0-511"}), 206)
    check("archive Range past the end", "getArchive", base + "/archive",
          c.request("GET", base + "/archive", headers={"Range": "bytes=99999999-"}), 416)
    check("archive If-None-Match *", "getArchive", base + "/archive",
          c.request("GET", base + "/archive", headers={"If-None-Match": "*"}), 304)

    # Jobs that do not exist, and paths that are no route.
    for op_id, method, target in (("getJob", "GET", f"/v1/jobs/{fake}"),
                                  ("getJob", "GET", "/v1/jobs/not-a-uuid"),
                                  ("cancelJob", "DELETE", f"/v1/jobs/{fake}"),
                                  ("listFrames", "GET", f"/v1/jobs/{fake}/frames"),
                                  ("getFrame", "GET", f"/v1/jobs/{fake}/frames/0"),
                                  ("getArtifact", "GET", f"/v1/jobs/{fake}/artifacts/report.json"),
                                  ("getArchive", "GET", f"/v1/jobs/{fake}/archive")):
        check("no such job", op_id, target, c.request(method, target), 404)
    ck.check_no_route("no route", "/v1/nope", c.request("GET", "/v1/nope"))

    # A running job, a full queue, cancels of every kind.
    r = check("long job", "submitJob", "/v1/jobs",
              c.request("POST", "/v1/jobs", LONG_SPEC, js), 202)
    long_job = r.json()["id"]
    wait_job(ck, c, long_job, {"running"}, 30, "long job")
    queued = []
    for i in range(2):
        r = check(f"queued {i}", "submitJob", "/v1/jobs",
                  c.request("POST", "/v1/jobs", QUEUED_SPEC, js), 202)
        queued.append(r.json()["id"])
    check("queue full", "submitJob", "/v1/jobs", c.request("POST", "/v1/jobs", QUEUED_SPEC, js),
          429)
    r = check("queued: stage null", "getJob", f"/v1/jobs/{queued[0]}",
              c.request("GET", f"/v1/jobs/{queued[0]}"), 200)
    if r.status == 200 and r.json().get("stage", "missing") is not None:
        ck.fail("queued job", f"stage {r.json().get('stage')!r}, not null")
    for op_id, suffix in (("listFrames", "/frames"), ("getFrame", "/frames/0"),
                          ("getArtifact", "/artifacts/report.json"), ("getArchive", "/archive")):
        target = f"/v1/jobs/{queued[0]}{suffix}"
        check("outputs of a queued job", op_id, target, c.request("GET", target), 409)
    for q in queued:
        check("cancel a queued job", "cancelJob", f"/v1/jobs/{q}",
              c.request("DELETE", f"/v1/jobs/{q}"), 200)
    check("cancel it again", "cancelJob", f"/v1/jobs/{queued[0]}",
          c.request("DELETE", f"/v1/jobs/{queued[0]}"), 409)
    check("cancel a running job", "cancelJob", f"/v1/jobs/{long_job}",
          c.request("DELETE", f"/v1/jobs/{long_job}"), 202)
    wait_job(ck, c, long_job, {"cancelled"}, 20, "cancelled job")
    check("a body over the limit", "cancelJob", f"/v1/jobs/{long_job}",
          c.raw(f"DELETE /v1/jobs/{long_job} HTTP/1.1\r\nHost: x\r\n"
                f"Authorization: Bearer {c.token}\r\nContent-Length: 999999999999\r\n\r\n"
                .encode()), 413)
    check("cancel a cancelled job", "cancelJob", f"/v1/jobs/{long_job}",
          c.request("DELETE", f"/v1/jobs/{long_job}"), 409)
    check("archive of a cancelled job", "getArchive", f"/v1/jobs/{long_job}/archive",
          c.request("GET", f"/v1/jobs/{long_job}/archive"), 409)

    # What the connection layer answers before any route (RFC 9112), over raw bytes.
    host = f"Host: 127.0.0.1:{c.port}\r\nAuthorization: Bearer {c.token}\r\n"
    for label, op_id, target, data, want in (
            ("space before a colon", "listJobs", "/v1/jobs",
             f"GET /v1/jobs HTTP/1.1\r\n{host}X-Bad : 1\r\n\r\n", 400),
            ("no Host", "getHealth", "/healthz", "GET /healthz HTTP/1.1\r\n\r\n", 400),
            ("Content-Length not a number", "submitJob", "/v1/jobs",
             f"POST /v1/jobs HTTP/1.1\r\n{host}Content-Length: -1\r\n\r\n", 400),
            ("Transfer-Encoding", "submitJob", "/v1/jobs",
             f"POST /v1/jobs HTTP/1.1\r\n{host}Transfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
             411),
            ("a target over 8 KiB", "getHealth", "/healthz",
             f"GET /healthz?{'x' * 9000} HTTP/1.1\r\n{host}\r\n", 414),
            ("a header line over 8 KiB", "getMetrics", "/metrics",
             f"GET /metrics HTTP/1.1\r\n{host}X-Long: {'y' * 9000}\r\n\r\n", 431),
            ("HTTP/2.0", "getReadiness", "/readyz", f"GET /readyz HTTP/2.0\r\n{host}\r\n", 505)):
        check(label, op_id, target, c.raw(data.encode()), want)
    # A head that never ends: 408 after --header-timeout (1 s).
    check("head too slow", "getHealth", "/healthz",
          c.raw(f"GET /healthz HTTP/1.1\r\n{host}".encode(), timeout=10), 408)

    # One body being read holds the only body slot (--http-threads 2): the next submission
    # waits a second, then gets 503 busy. The first then stops sending and is cut off: 408.
    # --io-timeout 1 allows 1 s plus 1 s per 16 KiB: 2 KiB every 0.1 s keeps it going.
    slow = c.connect()
    try:
        slow.sendall(f"POST /v1/jobs HTTP/1.1\r\n{host}Content-Type: application/json\r\n"
                     f"Content-Length: 4000000\r\n\r\n ".encode())
        time.sleep(0.5)  # a worker has it, and its slot
        busy = c.connect()
        try:
            busy.sendall(f"POST /v1/jobs HTTP/1.1\r\n{host}Content-Type: application/json\r\n"
                         f"Content-Length: {len(QUEUED_SPEC)}\r\n\r\n".encode() + QUEUED_SPEC)
            busy.setblocking(False)
            got = b""
            end = time.monotonic() + 5
            while time.monotonic() < end:  # keep the slow body going while waiting
                slow.sendall(b" " * 2048)
                try:
                    chunk = busy.recv(65536)
                    if not chunk:
                        break
                    got += chunk
                    if b"\r\n\r\n" in got and len(got.split(b"\r\n\r\n", 1)[1]) >= int(
                            re.search(rb"(?i)content-length: *(\d+)", got).group(1)):
                        break
                except BlockingIOError:
                    pass
                time.sleep(0.1)
            busy.setblocking(True)
            check("no body slot free within 1 s", "submitJob", "/v1/jobs",
                  recv_response(busy, data=got), 503)
        finally:
            busy.close()
        check("body too slow", "submitJob", "/v1/jobs", recv_response(slow), 408)
    finally:
        slow.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=["static", "live"])
    ap.add_argument("document")
    ap.add_argument("--oas-schema", default=OAS_SCHEMA,
                    help="the official OAS 3.0 JSON Schema (Debian: openapi-specification)")
    ap.add_argument("--binary", help="live: the tracevol binary")
    ap.add_argument("--vtk", help="live: a small legacy .vtk field to upload")
    ap.add_argument("--time-limit", type=int, default=120, help="live: seconds in all")
    args = ap.parse_args()
    t0 = time.monotonic()
    try:
        doc = load_document(args.document)
    except (OSError, yaml.YAMLError) as e:
        print(f"FAIL {args.document}: {e}")
        return 1
    problems = static_problems(doc, args.oas_schema)
    for p in problems:
        print(f"FAIL {args.document}: {p}")
    if problems:
        print(f"{len(problems)} problem(s) in {args.document}")
        return 1
    print(f"ok   {args.document}: valid OpenAPI {doc['openapi']}, references, path parameters, "
          f"operationIds and required headers consistent")
    cases, failures = self_test(doc, args.oas_schema)
    for f in failures:
        print(f"FAIL self-test: the checker misses {f}")
    if failures:
        return 1
    print(f"ok   self-test: {cases} broken copies of the document are each caught")
    if args.mode == "static":
        return 0
    if not args.binary or not args.vtk:
        ap.error("live needs --binary and --vtk")
    ck = live(doc, args)
    print(f"\n{ck.checks} answers checked in {time.monotonic() - t0:.1f} s")
    if ck.mismatches:
        print(f"{len(ck.mismatches)} mismatch(es) between the server and {args.document}:")
        for m in ck.mismatches:
            print(f"  {m}")
        return 1
    print("the server answers as documented")
    return 0


if __name__ == "__main__":
    sys.exit(main())
