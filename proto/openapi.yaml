# pdeface HTTP API v1. Served by pdeface-server (server/) at /openapi.yaml.
# Tests (tests/server/ with a YAML-subset reader, tests/contract/ with PyYAML) read this file and check real replies against it, so it
# keeps to plain YAML: block mappings and sequences, flow lists, one-line scalars.
openapi: 3.1.0
info:
  title: pdeface expression synthesis
  version: 1.0.0
  description: "Facial expressions from PDE boundary curves (Bloor-Wilson surfaces) with FACS action units, returned as glTF 2.0 (optionally Draco-compressed) or OBJ. Every error has one shape: Error, the refusals of the request head included. Limits: request bodies at most 65536 bytes however framed (413 over it; compressed bodies 415), a request line at most 8192 bytes (414), each header at most 8192 bytes, at most 100 headers and 32768 bytes of head (431), the whole request within the read timeout (408), HTTP/1.1 requests need one Host (400), Content-Length and Transfer-Encoding together or twice are refused (400), only Transfer-Encoding chunked is understood (501), a body on GET/HEAD/OPTIONS/DELETE is refused (400), a %00 in the target is refused (400), at most 128 AUs per request, each weight finite and in [0, 1] (an expression and explicit AUs on the same descriptor add up), resolution u_per_patch 1..64, v_samples 3..512 and at most 328192 grid vertices. Names a model lacks: one policy on every route (/v1/face, /v1/synthesize, /v1/rig, /v1/animate, and the CLI): an action unit of the FACS catalogue the model has no descriptor for (AU23), an ARKit-52 or ICT shape it cannot make or that has no AU (eyeLookUpLeft, tongueOut), a tracker channel (Live Link Face's HeadYaw ... RightEyeRoll) and an expression's AUs it lacks are skipped and named in the X-Skipped-Aus header (and, in rigs, in mesh.extras.pdeface.skipped), never an error; a name that is none of these (smile, AU99) is an error naming the field. Methods: a path asked with a method it does not take answers 405 with an Allow header listing the methods it takes, and so do TRACE and CONNECT on any path; a method the server does not implement (not GET, HEAD, POST, PUT, DELETE, OPTIONS, PATCH, TRACE, CONNECT) answers 501 not_implemented, field method; OPTIONS on any path answers 204 with the same Allow (and, for a --cors-origin, the CORS preflight headers). Replies that can be compressed (JSON, text, static files, rigs) carry Vary: Accept-Encoding. The server's work budget (--work-mb, default 30 MiB) holds the memory of builds and replies in flight: a mesh or rig whose build could never fit is refused with 400 out_of_range (field resolution, or aus for rigs; with the defaults about 73000 vertices as Draco glb, 77000 as OBJ, 127000 as plain glb), one that must wait is answered 503 busy with Retry-After after 30 s; request heads and bodies beyond 2 KiB a connection share --buffer-mb (503 busy when full); a path over 1024 bytes (128 under /v1/models/ and for OPTIONS) is a 404. Encoded replies being written to clients hold the send part of the work budget (--send-mb, default 20 MiB; a body sent to several clients counts once; one connection's reply at most --send-connection-mb, 503 busy over it); a client that takes a reply slower than --min-send-kib (16 KiB/s) over each --min-rate-window-s (10 s) is dropped (the connection reset, the access log line marked aborted:slow_reader with the body bytes actually sent). HTTP: Accept-Encoding is one list over all its lines, a coding with q=0 is never applied (the server picks br, then gzip, on every route and static file); If-None-Match is one list over all its lines; an absolute-form target (GET http://host/path) is served as its path; an HTTP/1.0 request gets a Content-Length reply, never chunked (a rig's gzip only when its compressed copy fits the work budget), and Connection: close unless it sent Connection: keep-alive."
  # The repository states no licence for its code; the bundled models are MIT (ICT-FaceKit).
  license:
    name: "no licence stated for the service; the bundled models: MIT (models/LICENSE.ict-facekit)"
    identifier: LicenseRef-pdeface-unlicensed
# No authentication: the API is public and read-only. The admin routes (POST /admin/reload,
# present only with --admin-token) are not part of this document.
security: []
servers:
  - url: http://127.0.0.1:8080
paths:
  /healthz:
    get:
      operationId: getHealthz
      summary: "200 while the process serves HTTP (before models are loaded too)."
      responses:
        '200':
          description: serving
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /readyz:
    get:
      operationId: getReadyz
      summary: "200 once the models are loaded and the fast path is built; 503 before."
      responses:
        '200':
          description: ready
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
        '503':
          description: models still loading
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/models:
    get:
      operationId: listModels
      summary: "Every served model's facts; the default model is the one requests without a model get."
      responses:
        '200':
          description: the models
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelList'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/models/{id}:
    get:
      operationId: getModel
      summary: "One model's facts: curves, patches, modes, closure, smoothing, units, AUs with FACS names and the curves each moves (1-based), bytes."
      parameters:
        - name: id
          in: path
          required: true
          example: ict-hifi
          schema:
            type: string
      responses:
        '200':
          description: the model
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelFacts'
        '404':
          description: "no such model (code not_found, field id)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/models/{id}/file:
    get:
      operationId: getModelFile
      summary: "The model as a .pdef file (proto/model-format.md), for clients that solve faces themselves (the web page's local mode, core/ compiled to WebAssembly): the file's own bytes when the model was loaded from a .pdef, else a lossless .pdef (float64 coefficients) of the numbers served. ETag is the bytes' SHA-256; Cache-Control public, no-cache (revalidate: a restarted server may serve other numbers under the same id); If-None-Match gives 304."
      parameters:
        - name: id
          in: path
          required: true
          example: ict-hifi
          schema:
            type: string
      responses:
        '200':
          description: the .pdef bytes (about 15-21 KB for the bundled models)
          headers:
            ETag:
              schema:
                type: string
            Cache-Control:
              schema:
                type: string
          content:
            application/octet-stream:
              schema:
                type: string
                format: binary
        '304':
          description: If-None-Match names the current ETag
        '404':
          description: "no such model (code not_found, field id)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/models/{id}/avatar:
    get:
      operationId: getModelAvatar
      summary: "The model's avatar companion file (proto/avatar-format.md: the head, mouth socket, gums and tongue, teeth, eyeballs, irises and pupils, and each scan shape's deltas on them), for clients that assemble the avatar themselves (the web page's local mode: the page engine's (clients/web/engine/) assemble_avatar gives the same parts as part=avatar on /v1/synthesize). The bytes are the companion file's (core's save_avatar of the avatar the server poses, which re-creates the file byte for byte). ETag is the bytes' SHA-256; Cache-Control public, no-cache; If-None-Match gives 304. /v1/models/{id} says whether a model has one (avatar, null without)."
      parameters:
        - name: id
          in: path
          required: true
          example: ict-hifi
          schema:
            type: string
      responses:
        '200':
          description: the avatar file's bytes (about 450 KB for ict-hifi)
          headers:
            ETag:
              schema:
                type: string
                pattern: '^"[0-9a-f]{64}"$'
            Cache-Control:
              schema:
                type: string
                enum: ['public, no-cache']
          content:
            application/octet-stream:
              schema:
                type: string
                format: binary
        '304':
          description: If-None-Match names the current ETag
        '404':
          description: "no such model, or the model has no avatar (code not_found, field id; the message names the model)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/aus:
    get:
      operationId: listActionUnits
      summary: "The FACS action-unit catalogue, which models have each AU (and which sides), and the intensity letters."
      responses:
        '200':
          description: the catalogue
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/AuCatalogue'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/expressions:
    get:
      operationId: listExpressions
      summary: "Named expressions: the thesis's four recipes (section 5.5) and Table 5-3's six, with their AUs and which each model has."
      responses:
        '200':
          description: the expressions
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ExpressionList'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/synthesize:
    post:
      operationId: synthesize
      summary: "A face with action units and/or an expression, as glb (default, Draco-compressed by default), gltf or OBJ."
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/SynthesizeRequest'
            example:
              aus:
                AU12: 0.8
                AU4: C
              expression: happy
              expression_weight: 0.6
              resolution:
                u_per_patch: 6
                v_samples: 37
      parameters:
        - name: If-None-Match
          in: header
          required: false
          schema:
            type: string
      responses:
        '200':
          description: "the mesh: glb (model/gltf-binary), gltf (model/gltf+json) or OBJ (text/plain; charset=utf-8, gzip or brotli-compressed for clients that accept it)"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
            Cache-Control:
              $ref: '#/components/headers/MeshCacheControl'
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            Content-Length:
              $ref: '#/components/headers/ContentLength'
            Content-Disposition:
              $ref: '#/components/headers/MeshContentDisposition'
            X-Vertex-Count:
              $ref: '#/components/headers/Count'
            X-Triangle-Count:
              $ref: '#/components/headers/Count'
            X-Model:
              $ref: '#/components/headers/XModel'
            X-Cache:
              $ref: '#/components/headers/XCache'
            X-Skipped-Aus:
              $ref: '#/components/headers/XSkippedAus'
            Server-Timing:
              $ref: '#/components/headers/ServerTiming'
          content:
            model/gltf-binary:
              schema:
                type: string
                format: binary
            model/gltf+json:
              schema:
                type: string
            text/plain:
              schema:
                type: string
        '304':
          description: "If-None-Match named the reply's ETag; no body"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
        '400':
          description: "malformed JSON, an unknown key, a wrong type, a weight that is not a finite number in [0, 1], a resolution over the cap, an unknown format or compression, bad Draco options (code invalid_argument or out_of_range; field names the input, e.g. aus.AU12)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model or expression, or an AU number FACS does not have (AU99) (code not_found; field model, aus.<name> or expression); AUs the model lacks are skipped (X-Skipped-Aus)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '412':
          description: "If-None-Match named the reply's ETag: a POST's precondition fails (code precondition_failed, field If-None-Match)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '413':
          description: "body over 65536 bytes, however framed (Content-Length over it: answered at once; chunked: once the cap is passed) (code payload_too_large, field body)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '415':
          description: "a Content-Type other than application/json (code unsupported_media_type, field Content-Type), or a compressed body (Content-Encoding; field Content-Encoding)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '500':
          description: "internal fault (code internal), logged"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/face:
    get:
      operationId: getFace
      summary: "The same as POST /v1/synthesize, from query parameters (for curl and HTTP caches). Each parameter at most once; unknown parameters are an error."
      parameters:
        - name: aus
          in: query
          required: false
          description: "comma-separated NAME[:WEIGHT], e.g. AU12:0.8,L6:0.4,AU4:C (weight 1 when omitted). A WEIGHT in a query (here, in expression and expression_weight) is what the CLI takes after NAME=: a decimal number (optional sign, digits with an optional point, optional exponent: 0.8, .5, 5e-1) or a FACS intensity letter A..E (either case), at most 64 bytes and finite; no hexadecimal (0x1p-1), inf, nan or spaces (tests/weight_cases.txt)"
          example: 'AU12:0.8,AU4:C'
          schema:
            type: string
        - name: expression
          in: query
          required: false
          description: "NAME[:WEIGHT], e.g. happy:0.6"
          example: 'happy:0.6'
          schema:
            type: string
        - name: expression_weight
          in: query
          required: false
          schema:
            type: string
        - name: model
          in: query
          required: false
          schema:
            type: string
        - name: format
          in: query
          required: false
          schema:
            type: string
            enum: [glb, gltf, obj]
        - name: compression
          in: query
          required: false
          schema:
            type: string
            enum: [draco, none]
        - name: part
          in: query
          required: false
          description: "face (default): the PDE face alone; avatar: the face joined to the model's head, eyes, teeth and mouth interior (one node per part; glb or gltf only; 404 not_found naming part for a model without an avatar file). With avatar, aus may name gaze: AU61-AU64 (eyes left, right, up, down; both eyes; L61..R64 one eye) and ARKit's eyeLookIn/Out/Up/Down Left/Right, turning the eyeballs, irises and pupils about their centres (30 deg to the side, 25 up, 30 down at weight 1; per eye and direction the weights add up to at most 1); the face alone refuses AU61 (404, no such descriptor)"
          schema:
            type: string
            enum: [face, avatar]
        - name: u_per_patch
          in: query
          required: false
          example: 6
          schema:
            type: integer
        - name: v_samples
          in: query
          required: false
          example: 37
          schema:
            type: integer
        - name: draco_position_bits
          in: query
          required: false
          schema:
            type: integer
        - name: draco_normal_bits
          in: query
          required: false
          schema:
            type: integer
        - name: draco_texcoord_bits
          in: query
          required: false
          schema:
            type: integer
        - name: draco_speed
          in: query
          required: false
          schema:
            type: integer
        - name: draco_normal_prediction
          in: query
          required: false
          schema:
            type: string
            enum: [geometric, difference]
      responses:
        '200':
          description: "the mesh, as POST /v1/synthesize's: glb (model/gltf-binary, the default), gltf (model/gltf+json) or OBJ (text/plain)"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
            Cache-Control:
              $ref: '#/components/headers/MeshCacheControl'
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            Content-Length:
              $ref: '#/components/headers/ContentLength'
            Content-Disposition:
              $ref: '#/components/headers/MeshContentDisposition'
            X-Vertex-Count:
              $ref: '#/components/headers/Count'
            X-Triangle-Count:
              $ref: '#/components/headers/Count'
            X-Model:
              $ref: '#/components/headers/XModel'
            X-Cache:
              $ref: '#/components/headers/XCache'
            X-Skipped-Aus:
              $ref: '#/components/headers/XSkippedAus'
            Server-Timing:
              $ref: '#/components/headers/ServerTiming'
          content:
            model/gltf-binary:
              schema:
                type: string
                format: binary
            model/gltf+json:
              schema:
                type: string
            text/plain:
              schema:
                type: string
        '206':
          description: "a Range of one range: that slice, with Content-Range (a Range of several ranges is ignored: the whole 200)"
        '304':
          description: "If-None-Match named the reply's ETag (no body, no Content-Length)"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
        '400':
          description: "bad input, including explicit AUs on one descriptor whose weights add up past 1 (code out_of_range, field aus.<name>)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '416':
          description: "a single range past the end of the reply (code range_not_satisfiable, field Range; Content-Range bytes */LENGTH)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model or expression, or an AU number FACS does not have (AU99); AUs the model lacks are skipped (X-Skipped-Aus)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/storage:
    get:
      operationId: getStorage
      summary: "Storage figures: each model's bytes in memory (neutral, each descriptor, total) and on disk (.pdef), the same face (happy, default resolution) as OBJ, plain glb and Draco glb, the ratios, and the thesis's figures beside them."
      responses:
        '200':
          description: the figures
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Storage'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/rig:
    get:
      operationId: getRig
      summary: "A blendshape rig: the neutral PDE face with one morph target per action unit (the exact PDE displacement, POSITION and optionally NORMAL deltas), target names in mesh.extras.targetNames, mesh.weights all 0. Uncompressed by default: the one form every viewer and DCC tool reads (Blender 3.4's importer reads neither Draco nor meshopt); gzip-compressed on the wire (Content-Encoding gzip, about half the bytes) for clients that send Accept-Encoding gzip. compression=meshopt gives EXT_meshopt_compression with KHR_mesh_quantization (both required; positions and position deltas on a 16-bit grid, each within 0.01 mm of its float, the node's translation and scale putting them back in metres; normals 8-bit octahedral, normal deltas 8-bit, texture coordinates 12-bit; the avatar profiles' meshopt stays lossless float; the fallback buffer is a placeholder without data, so the loader needs a meshopt decoder). Draco cannot carry morph targets. Names the model lacks are skipped (X-Skipped-Aus, mesh.extras.pdeface.skipped). Caps: at most 64 targets and 64 MiB of morph data (avatar rigs: 72 targets, and the server's work budget: the default list at the default grid fits the default --work-mb 30)."
      parameters:
        - name: part
          in: query
          required: false
          description: "face (default): the PDE face's rig, the same bytes as a request without part; avatar: one node and mesh per part of the avatar (as GET /v1/face?part=avatar, the same materials), each mesh with the morph targets that move that part and only those, in its own extras.targetNames (three.js morphTargetDictionary is per mesh); the face has every descriptor target, the head's include the seam's motion; gaze targets (AU61-AU64, or eyeLook* per eye under names=arkit) on the eyeball, iris and pupil meshes, in the default list too. Targets that move few vertices are glTF sparse accessors. 404 not_found naming part for a model without an avatar file"
          schema:
            type: string
            enum: [face, avatar]
        - name: aus
          in: query
          required: false
          description: "comma-separated targets, FACS (AU12, 12, L12) or ARKit / ICT names (mouthSmileLeft, mouthSmile_L); default: every descriptor of the model (names=facs) or every ARKit-52 shape the model can make followed by every descriptor no such shape uses, under its FACS name (names=arkit), so no descriptor is left out"
          example: 'AU1,L12,mouthSmileRight,mouthRollLower,mouthRollUpper,eyeLookUpLeft'
          schema:
            type: string
        - name: names
          in: query
          required: false
          description: "facs (AU12, L12; default) or arkit: ARKit-52 names (an AU that is one shape takes its name, L12 -> mouthSmileLeft; a bilateral AU with two one-sided shapes becomes both, AU12 -> mouthSmileLeft + mouthSmileRight; AU28 -> mouthRollLower + mouthRollUpper; an AU with no ARKit shape, e.g. AU26, keeps its FACS name). A name going in is the name coming out in the set asked for."
          schema:
            type: string
            enum: [facs, arkit]
        - name: model
          in: query
          required: false
          schema:
            type: string
        - name: format
          in: query
          required: false
          schema:
            type: string
            enum: [glb, gltf]
        - name: compression
          in: query
          required: false
          schema:
            type: string
            enum: [none, meshopt]
        - name: normals
          in: query
          required: false
          description: "true (default): NORMAL morph targets, exact at weight 1; false: POSITION only"
          schema:
            type: string
        - name: u_per_patch
          in: query
          required: false
          example: 6
          schema:
            type: integer
        - name: v_samples
          in: query
          required: false
          example: 37
          schema:
            type: integer
        - name: If-None-Match
          in: header
          required: false
          schema:
            type: string
      responses:
        '200':
          description: "the rig; headers as for meshes plus X-Morph-Targets, and Content-Encoding gzip when the client accepts it (then a weak ETag; a rig too large for its compressed copy to fit the work budget is compressed as it is sent, with chunked transfer coding and no Content-Length)"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
            Cache-Control:
              $ref: '#/components/headers/MeshCacheControl'
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            Content-Length:
              $ref: '#/components/headers/RigContentLength'
            Content-Disposition:
              $ref: '#/components/headers/MeshContentDisposition'
            X-Vertex-Count:
              $ref: '#/components/headers/Count'
            X-Triangle-Count:
              $ref: '#/components/headers/Count'
            X-Model:
              $ref: '#/components/headers/XModel'
            X-Cache:
              $ref: '#/components/headers/XCache'
            X-Skipped-Aus:
              $ref: '#/components/headers/XSkippedAus'
            Server-Timing:
              $ref: '#/components/headers/ServerTiming'
            X-Morph-Targets:
              $ref: '#/components/headers/Count'
            Content-Encoding:
              $ref: '#/components/headers/RigContentEncoding'
          content:
            model/gltf-binary:
              schema:
                type: string
                format: binary
            model/gltf+json:
              schema:
                type: string
        '206':
          description: "a Range of one range: that slice, with Content-Range (several ranges: the whole 200); one past the end: 416 in the Error shape"
        '304':
          description: "If-None-Match named the reply's ETag; no body"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
        '400':
          description: "an unknown parameter or value (names, format, compression draco, normals), a weight in aus, a resolution or target count over the cap (field names the input)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model, or an AU number FACS does not have (AU99; field aus.<name>), or part avatar for a model without an avatar (field part). AUs and ARKit shapes the model lacks are skipped, not errors"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/avatar:
    get:
      operationId: getAvatarProfile
      summary: "The avatar as a web front-end loads it unmodified (proto/avatar-profiles.md, core/rig/avatar_profile.h): the avatar rig (GET /v1/rig?part=avatar) under a root node Armature holding a Mixamo-named humanoid skeleton (Hips, Spine, Spine1, Spine2, Neck, Head, HeadTop_End, LeftEye, RightEye, the arms, hands, fingers and legs; the body and limbs empty joints, the neck, head and eyes placed from the scan), the head's parts under Head and each eye's under LeftEye / RightEye, and morph targets named as the profile asks: talkinghead (TalkingHead 1.7's showAvatar) and vrm: Apple's 52 ARKit shapes, the 15 Oculus visemes (viseme_sil ... viseme_U) and TalkingHead's mouthOpen, mouthSmile, eyesClosed, eyesLookUp, eyesLookDown (72); arkit: the 52. Targets the data has no shape for are built from recipes (asset.extras.pdeface.derived lists each with its recipe and source). vrm adds the VRMC_vrm 1.0 extension: humanoid bones, the expression presets bound to the targets, lookAt (expression type, the eyeLook targets), meta with the data's licence. Uncompressed without NORMAL morphs by default (TalkingHead's loader has no meshopt decoder and Draco cannot carry morph targets; with NORMAL morphs the profile needs more than the default work budget). Headers, caching, gzip and Range as GET /v1/rig."
      parameters:
        - name: profile
          in: query
          required: false
          description: "talkinghead (default), vrm or arkit"
          example: vrm
          schema:
            type: string
            enum: [talkinghead, vrm, arkit]
        - name: model
          in: query
          required: false
          schema:
            type: string
        - name: format
          in: query
          required: false
          schema:
            type: string
            enum: [glb, gltf]
        - name: compression
          in: query
          required: false
          description: "none (default; TalkingHead reads it) or meshopt (EXT_meshopt_compression: a loader with a meshopt decoder, as three-vrm's examples set)"
          schema:
            type: string
            enum: [none, meshopt]
        - name: normals
          in: query
          required: false
          description: "false (default): POSITION morphs only; true: NORMAL morphs too (about twice the bytes; over the default --work-mb at the default grid)"
          schema:
            type: string
        - name: u_per_patch
          in: query
          required: false
          schema:
            type: integer
        - name: v_samples
          in: query
          required: false
          schema:
            type: integer
        - name: If-None-Match
          in: header
          required: false
          schema:
            type: string
      responses:
        '200':
          description: "the profile's glb (or glTF); headers as GET /v1/rig's"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
            Cache-Control:
              $ref: '#/components/headers/MeshCacheControl'
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            Content-Length:
              $ref: '#/components/headers/RigContentLength'
            Content-Disposition:
              $ref: '#/components/headers/MeshContentDisposition'
            X-Vertex-Count:
              $ref: '#/components/headers/Count'
            X-Triangle-Count:
              $ref: '#/components/headers/Count'
            X-Model:
              $ref: '#/components/headers/XModel'
            X-Cache:
              $ref: '#/components/headers/XCache'
            X-Skipped-Aus:
              $ref: '#/components/headers/XSkippedAus'
            Server-Timing:
              $ref: '#/components/headers/ServerTiming'
            X-Morph-Targets:
              $ref: '#/components/headers/Count'
            Content-Encoding:
              $ref: '#/components/headers/RigContentEncoding'
          content:
            model/gltf-binary:
              schema:
                type: string
                format: binary
            model/gltf+json:
              schema:
                type: string
        '206':
          description: "a Range of one range: that slice, with Content-Range (several ranges: the whole 200); one past the end: 416 in the Error shape"
        '304':
          description: "If-None-Match named the reply's ETag; no body"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
        '400':
          description: "an unknown profile (field profile), an unknown parameter or value, a resolution over the cap, or a profile over the work budget (field aus)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model, or a model without an avatar (field part)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/speak:
    post:
      operationId: speak
      summary: "Text to speech and its lip-sync: eSpeak NG (run as a subprocess, never through a shell, killed after 10 s) speaks the text and reports each word and phoneme with its time; each phoneme becomes an Oculus viseme (proto/avatar-profiles.md), and the visemes a weight curve each with coarticulation (Cohen and Massaro's dominance blend: a viseme fades into the next, the weights sum to 1), sampled at 30 keys a second, with blinks and small gaze moves (eyeLook* up to 0.12) seeded by the text. One JSON reply: the WAV (base64, mono 16-bit PCM), TalkingHead's speakAudio timings (words, wtimes, wdurations, visemes, vtimes, vdurations; ms) and the animation as a glTF LINEAR sampler over the profile's targets it moves (times in s, values key-major), to play on GET /v1/avatar's targets of the same profile. Text: at most 500 bytes (about 30 s of speech; the audio is capped at 60 s)."
      requestBody:
        required: true
        content:
          application/json:
            example: {"text": "Hello, I am a face made of boundary curves.", "voice": "en-us", "rate": 165}
            schema:
              type: object
              additionalProperties: false
              required: [text]
              properties:
                text:
                  type: string
                  description: "1..500 bytes of UTF-8 with something to say; no control characters but tab and newline"
                  example: "Hello, I am a face made of boundary curves."
                voice:
                  type: string
                  description: "an eSpeak NG voice (espeak-ng --voices): [A-Za-z0-9_+-], 1..40 bytes; default en-us"
                  example: en-us
                rate:
                  type: number
                  description: "words a minute, 80..450; default 165"
                  example: 165
                model:
                  type: string
                profile:
                  type: string
                  enum: [talkinghead, vrm, arkit]
      responses:
        '200':
          description: "the speech"
          headers:
            X-Speech-Duration:
              description: "the audio's length, seconds"
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Speech'
        '400':
          description: "no, empty or too long text, control characters or bad UTF-8 (field text), a voice name of other characters (field voice), a rate outside 80..450 (field rate), an unknown key (named), a body that is not a JSON object (field body)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model, or a voice eSpeak NG does not have (field voice)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '500':
          description: "the speech helper failed or timed out"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /v1/animate:
    post:
      operationId: animate
      summary: "The rig of the AUs the keyframes use plus one glTF animation (channel path weights) of their morph-target weights (with part avatar: the avatar rig of GET /v1/rig?part=avatar, one channel per mesh with targets, each driving that mesh's targets in its order; gaze names in keyframes become gaze targets). Keyframes are interpolated in AU space, so one expression blends into the next without passing through neutral. interpolation linear: LINEAR keys; cubic: CUBICSPLINE with monotone (PCHIP) tangents, zero at the ends, no overshoot; with fps the curve is sampled and written as LINEAR keys. Caps: 256 keyframes, 60 s, keys at least 0.001 s apart, fps 1..120."
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/AnimateRequest'
            example:
              keyframes:
              - t: 0
                expression: neutral
              - t: 0.8
                expression: happy
              - t: 1.6
                aus:
                  AU9: 1
                  mouthRollLower: 0.7
                  mouthRollUpper: 0.3
              resolution:
                u_per_patch: 6
                v_samples: 37
      parameters:
        - name: If-None-Match
          in: header
          required: false
          schema:
            type: string
      responses:
        '200':
          description: "the animated rig (glb or gltf); headers as GET /v1/rig, X-Skipped-Aus when keyframes name what the model lacks. Targets: one per name the keyframes give (mouthRollLower and mouthRollUpper stay two) and per AU of their expressions, named by names= as in GET /v1/rig"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
            Cache-Control:
              $ref: '#/components/headers/MeshCacheControl'
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            Content-Length:
              $ref: '#/components/headers/RigContentLength'
            Content-Disposition:
              $ref: '#/components/headers/MeshContentDisposition'
            X-Vertex-Count:
              $ref: '#/components/headers/Count'
            X-Triangle-Count:
              $ref: '#/components/headers/Count'
            X-Model:
              $ref: '#/components/headers/XModel'
            X-Cache:
              $ref: '#/components/headers/XCache'
            X-Skipped-Aus:
              $ref: '#/components/headers/XSkippedAus'
            Server-Timing:
              $ref: '#/components/headers/ServerTiming'
            X-Morph-Targets:
              $ref: '#/components/headers/Count'
            Content-Encoding:
              $ref: '#/components/headers/RigContentEncoding'
          content:
            model/gltf-binary:
              schema:
                type: string
                format: binary
            model/gltf+json:
              schema:
                type: string
        '304':
          description: "If-None-Match named the reply's ETag; no body (GET only: a POST with a matching If-None-Match gets 412, code precondition_failed)"
          headers:
            ETag:
              $ref: '#/components/headers/ETag'
        '400':
          description: "malformed JSON, an unknown key, keyframes out of order or over the caps, all keyframes neutral, bad fps or interpolation (field names the input, e.g. keyframes[2].t)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '404':
          description: "unknown model, preset or expression, or an AU number FACS does not have (field e.g. keyframes[1].aus.AU99), or part avatar for a model without an avatar (field part)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '412':
          description: "If-None-Match named the reply's ETag: a POST's precondition fails (code precondition_failed, field If-None-Match)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '413':
          description: "body over 65536 bytes, however framed (Content-Length over it: answered at once; chunked: once the cap is passed) (code payload_too_large, field body)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '415':
          description: "a Content-Type other than application/json (code unsupported_media_type, field Content-Type), or a compressed body (Content-Encoding; field Content-Encoding)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /metrics:
    get:
      operationId: getMetrics
      summary: "Prometheus text format: pdeface_http_requests_total{route,status}, pdeface_http_request_duration_seconds (histogram by route), pdeface_http_response_body_bytes_total{route}, pdeface_cache_hits_total, pdeface_cache_misses_total, cache and basis gauges."
      responses:
        '200':
          description: metrics
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
          content:
            text/plain:
              schema:
                type: string
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /openapi.yaml:
    get:
      operationId: getOpenApi
      summary: This document.
      responses:
        '200':
          description: the document
          content:
            application/yaml:
              schema:
                type: string
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /:
    get:
      operationId: getIndex
      summary: "The web client (index.html of --web-root) when there is one, else a JSON index of the routes."
      responses:
        '200':
          description: "the page (text/html, with the static files' ETag, Last-Modified and Cache-Control; If-None-Match or If-Modified-Since give 304), or without a web root the index"
          headers:
            Vary:
              $ref: '#/components/headers/VaryAcceptEncoding'
            ETag:
              $ref: '#/components/headers/StaticETag'
            Last-Modified:
              $ref: '#/components/headers/LastModified'
            Cache-Control:
              $ref: '#/components/headers/StaticCacheControl'
          content:
            text/html:
              schema:
                type: string
            application/json:
              schema:
                $ref: '#/components/schemas/Index'
        '4XX':
          description: "a refused request head (400, 408, 414, 431, 501) or a method the path does not take (405, with Allow)"
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
components:
  headers:
    ETag:
      description: "names the canonical request (quoted, 32 hex digits); weak (W/) on a reply the server may compress for this client (OBJ text, gzipped rigs)"
      required: true
      schema:
        type: string
        pattern: '^(W/)?"[0-9a-f]{32}"$'
    MeshCacheControl:
      description: "caches keep the bytes and revalidate: a restarted server may serve another model under the same id"
      required: true
      schema:
        type: string
        enum: ['public, no-cache']
    VaryAcceptEncoding:
      description: "the reply may be compressed for clients that accept it (Origin too when the request had one)"
      required: true
      schema:
        type: string
        pattern: 'Accept-Encoding'
    ContentLength:
      required: true
      schema:
        type: string
        pattern: '^[0-9]+$'
    RigContentLength:
      description: "the body's length in bytes; absent, with Transfer-Encoding chunked, when a rig whose gzip-compressed copy would not fit the work budget beside it (the default 58-target rig at the default --work-mb) is compressed as it is sent"
      required: false
      schema:
        type: string
        pattern: '^[0-9]+$'
    MeshContentDisposition:
      description: "inline, with a file name from the model id and the kind: ict-hifi-face.glb, ict-hifi-rig.glb, ict-hifi-animation.gltf"
      required: true
      schema:
        type: string
        pattern: '^inline; filename="[A-Za-z0-9._-]+-(face|rig|animation|talkinghead|vrm|arkit)\.(glb|gltf|obj)"$'
    Count:
      required: true
      schema:
        type: string
        pattern: '^[0-9]+$'
    XModel:
      description: "the model id the reply was made with"
      required: true
      schema:
        type: string
    XCache:
      required: true
      schema:
        type: string
        enum: [hit, miss]
    XSkippedAus:
      description: "the names the model lacks, comma-separated, when any (see the policy in info)"
      required: false
      schema:
        type: string
        pattern: '^[A-Za-z0-9_]+(,[A-Za-z0-9_]+)*$'
    ServerTiming:
      description: "on a miss solve;dur=MS, draco;dur=MS (or gzip;dur=MS), build;dur=MS: the surface, the encode alone, the whole build, in milliseconds; on a hit cache;desc=\"hit\""
      required: true
      schema:
        type: string
        pattern: '^(cache;desc="hit"|solve;dur=[0-9.]+(, (draco|gzip);dur=[0-9.]+)?, build;dur=[0-9.]+)$'
    RigContentEncoding:
      description: "gzip when the request's Accept-Encoding accepts it (the whole reply; a Range is served uncompressed)"
      required: false
      schema:
        type: string
        enum: [gzip]
    StaticETag:
      description: "a static file's: weak, from its size and modification time"
      required: false
      schema:
        type: string
        pattern: '^W/"[0-9a-f]+-[0-9a-f]+"$'
    LastModified:
      description: "a static file's modification time (IMF-fixdate)"
      required: false
      schema:
        type: string
        pattern: '^[A-Z][a-z]{2}, [0-9]{2} [A-Z][a-z]{2} [0-9]{4} [0-9]{2}:[0-9]{2}:[0-9]{2} GMT$'
    StaticCacheControl:
      description: "caches keep static files and revalidate (ETag, Last-Modified)"
      required: false
      schema:
        type: string
        enum: ['public, no-cache']
  schemas:
    Speech:
      type: object
      required: [model, profile, voice, rate, duration_s, audio, words, wtimes, wdurations, visemes, vtimes, vdurations, animation]
      properties:
        model:
          type: string
        profile:
          type: string
        voice:
          type: string
        rate:
          type: integer
        duration_s:
          type: number
        audio:
          type: object
          required: [content_type, sample_rate, base64]
          properties:
            content_type:
              type: string
              const: audio/wav
            sample_rate:
              type: integer
            base64:
              type: string
        words:
          type: array
          items:
            type: string
        wtimes:
          type: array
          items:
            type: number
        wdurations:
          type: array
          items:
            type: number
        visemes:
          type: array
          items:
            type: string
            enum: [sil, PP, FF, TH, DD, kk, CH, SS, nn, RR, aa, E, I, O, U]
        vtimes:
          type: array
          items:
            type: number
        vdurations:
          type: array
          items:
            type: number
        animation:
          type: object
          required: [name, interpolation, targets, times, values]
          properties:
            name:
              type: string
            interpolation:
              type: string
              const: LINEAR
            targets:
              type: array
              items:
                type: string
            times:
              type: array
              items:
                type: number
            values:
              type: array
              items:
                type: number
    Error:
      type: object
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message, field]
          additionalProperties: false
          properties:
            code:
              type: string
              description: "invalid_argument, out_of_range, not_found, route_not_found, method_not_allowed (405, with an Allow header), not_implemented (501, an unknown method or Transfer-Encoding), payload_too_large, bad_request, not_ready, busy, reload_busy (503 of POST /admin/reload: the new models' memory did not fit the work budget in time), cors_origin_not_allowed, internal"
            message:
              type: string
            field:
              type: [string, 'null']
              description: "the input the error concerns (aus.AU12, resolution.v_samples, model, body), or null"
    Health:
      type: object
      required: [status]
      properties:
        status:
          type: string
          enum: [ok]
    Ready:
      type: object
      required: [status, models]
      properties:
        status:
          type: string
          enum: [ready]
        models:
          type: array
          items:
            type: string
    Index:
      type: object
      required: [service, api, routes]
      properties:
        service:
          type: string
        api:
          type: string
        openapi:
          type: string
        routes:
          type: array
          items:
            type: string
    AnimateRequest:
      type: object
      additionalProperties: false
      properties:
        keyframes:
          type: array
          items:
            $ref: '#/components/schemas/Keyframe'
        preset:
          type: string
          enum: [thesis, happy-disgust]
          description: "instead of keyframes. thesis: neutral (0 s), happy (1), sad (2), fear (3), disgust (4), neutral (5); happy-disgust: neutral (0), happy (0.8), AU9 1 + AU17 0.7 (1.6)"
        interpolation:
          type: string
          enum: [linear, cubic]
        fps:
          type: number
          description: "0 or absent: one glTF key per keyframe; 1..120: the curve sampled at this rate, written as LINEAR"
        model:
          type: string
        names:
          type: string
          enum: [facs, arkit]
        format:
          type: string
          enum: [glb, gltf]
        compression:
          type: string
          enum: [none, meshopt]
        normals:
          type: boolean
        part:
          type: string
          enum: [face, avatar]
          description: "face (default) or avatar: the rig of GET /v1/rig?part=avatar"
        resolution:
          $ref: '#/components/schemas/Resolution'
    Keyframe:
      type: object
      additionalProperties: false
      required: [t]
      properties:
        t:
          type: number
          description: "seconds, 0..60, increasing"
        expression:
          type: string
        expression_weight:
          type: number
        aus:
          type: object
          description: "name to weight, as in SynthesizeRequest (FACS or ARKit names)"
    Resolution:
      type: object
      additionalProperties: false
      properties:
        u_per_patch:
          type: integer
          minimum: 1
          maximum: 64
          description: "grid rows per patch (default 12)"
        v_samples:
          type: integer
          minimum: 3
          maximum: 512
          description: "grid columns (default 73)"
    DracoOptions:
      type: object
      additionalProperties: false
      properties:
        position_bits:
          type: integer
          minimum: 1
          maximum: 20
          description: "default 14"
        normal_bits:
          type: integer
          minimum: 2
          maximum: 20
          description: "default 10"
        texcoord_bits:
          type: integer
          minimum: 1
          maximum: 20
          description: "default 12"
        speed:
          type: integer
          minimum: 0
          maximum: 10
          description: "default 7 (0 smallest .. 10 fastest)"
        normal_prediction:
          type: string
          enum: [geometric, difference]
          description: "default geometric: each normal predicted from the decoded positions around it (15 % smaller replies than difference, about 1.5 x its encode time; docs/BENCHMARKS.md)"
    SynthesizeRequest:
      type: object
      additionalProperties: false
      properties:
        model:
          type: string
          description: "model id (default: the server's default model, see /v1/models)"
        aus:
          type: object
          description: "AU name to weight: AU12 or 12 (both sides), L12 / R12 (one side), or an ARKit-52 / ICT name (mouthSmileLeft, mouthSmile_L, browInnerUp, jawOpen; Left is the subject's left) mapped through the model's own name table (its .pdef's, from the fit config's arkit_names) or, for a model without one, ICT's table, skipped (X-Skipped-Aus) when the model cannot make it; a number in [0, 1] or a FACS intensity letter A=0.2, B=0.4, C=0.6, D=0.8, E=1.0"
          additionalProperties:
            type: [number, string]
        expression:
          type: string
          description: "a name from /v1/expressions, or neutral"
        expression_weight:
          type: [number, string]
          description: "default 1"
        resolution:
          $ref: '#/components/schemas/Resolution'
        format:
          type: string
          enum: [glb, gltf, obj]
          description: "default glb"
        compression:
          type: string
          enum: [draco, none]
          description: "default draco (glb and gltf); obj is never compressed"
        draco:
          $ref: '#/components/schemas/DracoOptions'
        part:
          type: string
          enum: [face, avatar]
          description: "face (default): the PDE face alone; avatar: with the model's head, eyes, teeth and mouth interior (glb or gltf; gaze names in aus turn the eyes, as for GET /v1/face)"
    ModelAu:
      type: object
      required: [name, facs_name, side, region, curves, bytes_q16]
      properties:
        name:
          type: string
        facs_name:
          type: string
        side:
          type: string
          enum: [both, left, right]
        region:
          type: string
          enum: [upper, lower, '']
        curves:
          type: array
          items:
            type: integer
            minimum: 1
        bytes_q16:
          type: integer
          minimum: 0
    ModelFacts:
      type: object
      required: [id, name, curves, patches, modes, closure, smoothing, units, has_uv, source, licence, aus, bytes, default, synthetic, file, checksum_sha256, default_resolution, avatar]
      properties:
        id:
          type: string
        name:
          type: string
        curves:
          type: integer
          minimum: 4
        patches:
          type: integer
          minimum: 1
        modes:
          type: integer
          minimum: 0
        closure:
          type: string
          enum: [reflect, periodic]
        smoothing:
          type: number
        units:
          type: string
          enum: [m, cm, mm]
        has_uv:
          type: boolean
        source:
          type: string
        licence:
          type: string
        aus:
          type: array
          items:
            $ref: '#/components/schemas/ModelAu'
        bytes:
          type: object
          required: [file, neutral_q16, uv_q16, descriptors_q16, in_memory_f64]
          properties:
            file:
              type: integer
              minimum: 0
            neutral_q16:
              type: integer
              minimum: 0
            uv_q16:
              type: integer
              minimum: 0
            descriptors_q16:
              type: integer
              minimum: 0
            in_memory_f64:
              type: integer
              minimum: 0
        default:
          type: boolean
        synthetic:
          type: boolean
        file:
          type: [string, 'null']
          description: "the model file's name (null for a built-in synthetic model)"
        checksum_sha256:
          type: string
        default_resolution:
          $ref: '#/components/schemas/Resolution'
        avatar:
          description: "the model's avatar (part=avatar on /v1/face and /v1/synthesize), null when it has none"
          oneOf:
            - type: 'null'
            - type: object
              additionalProperties: false
              required: [file_bytes, file_sha256, file, parts]
              properties:
                file_bytes:
                  type: integer
                  minimum: 1
                  description: "bytes of the companion file (GET file)"
                file_sha256:
                  type: string
                  pattern: '^[0-9a-f]{64}$'
                file:
                  type: string
                  description: "where the companion file is served: /v1/models/{id}/avatar"
                parts:
                  type: array
                  description: "the parts beside the face, as the avatar glb's nodes name them"
                  items:
                    type: string
    ModelList:
      type: object
      required: [default, models]
      properties:
        default:
          type: string
        models:
          type: array
          items:
            $ref: '#/components/schemas/ModelFacts'
    AuCatalogue:
      type: object
      required: [aus, intensity_letters, weight_range, naming]
      properties:
        aus:
          type: array
          items:
            type: object
            required: [au, number, facs_name, region, models]
            properties:
              au:
                type: string
              number:
                type: integer
                minimum: 1
              facs_name:
                type: string
              region:
                type: string
                enum: [upper, lower, '']
              models:
                type: object
                description: "model id to the descriptor names it has for this AU (AU12, L12, R12)"
                additionalProperties:
                  type: array
                  items:
                    type: string
        intensity_letters:
          type: object
          required: [A, B, C, D, E]
          additionalProperties:
            type: number
        weight_range:
          type: array
          items:
            type: number
        naming:
          type: string
    ExpressionList:
      type: object
      required: [expressions]
      properties:
        expressions:
          type: array
          items:
            type: object
            required: [name, source, aus, models]
            properties:
              name:
                type: string
              source:
                type: string
              aus:
                type: array
                items:
                  type: object
                  required: [au, weight, main]
                  properties:
                    au:
                      type: string
                    weight:
                      type: number
                    main:
                      type: boolean
              models:
                type: object
                additionalProperties:
                  type: object
                  required: [available, missing]
                  properties:
                    available:
                      type: array
                      items:
                        type: string
                    missing:
                      type: array
                      items:
                        type: string
    Storage:
      type: object
      required: [units, models, thesis]
      properties:
        units:
          type: string
          enum: [bytes]
        models:
          type: array
          items:
            type: object
            required: [model, synthetic, in_memory, pdef_file_bytes, basis_bytes_default_resolution, face, ratios]
            properties:
              model:
                type: string
              synthetic:
                type: boolean
              in_memory:
                type: object
                required: [neutral_bytes, uv_bytes, descriptors_bytes, total_bytes, descriptors]
                properties:
                  neutral_bytes:
                    type: integer
                  uv_bytes:
                    type: integer
                  descriptors_bytes:
                    type: integer
                  total_bytes:
                    type: integer
                  descriptors:
                    type: array
                    items:
                      type: object
                      required: [name, curves, bytes]
                      properties:
                        name:
                          type: string
                        curves:
                          type: integer
                        bytes:
                          type: integer
              pdef_file_bytes:
                type: integer
                description: "bytes of the .pdef file (for a synthetic model: of the .pdef core would write)"
              basis_bytes_default_resolution:
                type: integer
              face:
                type: object
                required: [expression, expression_weight, resolution, vertices, triangles, obj_bytes, glb_bytes, draco_glb_bytes]
                properties:
                  expression:
                    type: string
                  expression_weight:
                    type: number
                  resolution:
                    $ref: '#/components/schemas/Resolution'
                  vertices:
                    type: integer
                  triangles:
                    type: integer
                  obj_bytes:
                    type: integer
                  glb_bytes:
                    type: integer
                  draco_glb_bytes:
                    type: integer
              ratios:
                type: object
                required: [obj_per_pdef_file, glb_per_pdef_file, draco_glb_per_pdef_file, obj_per_draco_glb, glb_per_draco_glb, obj_per_neutral_in_memory]
                additionalProperties:
                  type: number
              avatar:
                description: "the model's avatar companion file (<model>.avatar: head, eyes, teeth, mouth interior) beside the .pdef, and the happy avatar at the default resolution; null when the model has none"
                oneOf:
                  - type: 'null'
                  - type: object
                    required: [file_bytes, in_memory_bytes, parts, part_vertices, part_triangles, descriptors, file_per_pdef_file, glb_bytes, draco_glb_bytes, vertices, triangles]
                    properties:
                      file_bytes:
                        type: integer
                      in_memory_bytes:
                        type: integer
                      parts:
                        type: integer
                      part_vertices:
                        type: integer
                      part_triangles:
                        type: integer
                      descriptors:
                        type: integer
                      file_per_pdef_file:
                        type: number
                      glb_bytes:
                        type: integer
                      draco_glb_bytes:
                        type: integer
                      vertices:
                        type: integer
                      triangles:
                        type: integer
                      profiles:
                        description: "GET /v1/avatar per profile (talkinghead, vrm, arkit) with its defaults: the targets, the glb's bytes at most and the memory building it needs at most (the bounds the route holds in the work budget, --work-mb)"
                        type: object
                        additionalProperties:
                          type: object
                          required: [targets, glb_bytes_at_most, build_bytes_at_most]
                          properties:
                            targets:
                              type: integer
                            glb_bytes_at_most:
                              type: integer
                            build_bytes_at_most:
                              type: integer
        thesis:
          type: object
          required: [neutral_bytes, mesh_bytes_min, mesh_bytes_max, note]
          properties:
            neutral_bytes:
              type: integer
            mesh_bytes_min:
              type: integer
            mesh_bytes_max:
              type: integer
            note:
              type: string
