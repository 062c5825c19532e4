openapi: 3.0.3
info:
  title: KVP planning service
  version: 1.0.0
  description: |
    kvp-server plans robot tasks with knowledge (what the robot knows and can
    sense) and volumes (robots, objects, motions as convex sets). Plain
    HTTP/JSON; this file is the contract the server and libkvpclient follow
    (docs/service.md).

    Every error is `{"error": {"code", "message", "where"}}` with a 4xx/5xx
    status. `where` is null or points into the request: a JSON path of the
    body (`limits.max_nodes`), or a line and column inside a text field
    (`{"path": "domain", "line": 3, "column": 14}`).

    Version 1 has the health, scene, plan and check endpoints, and plan
    execution on robots over DDS (tag `execution`: `/v1/execute`,
    `/v1/executions/{id}`, `/v1/sense`, `/v1/robots`, `/v1/knowledge`;
    docs/dds.md). The execution routes answer 409 when the server runs
    without a DDS domain (`--dds-domain`).
  license:
    name: See LICENSE in the KVP repository
    url: https://example.invalid/kvp/LICENSE
servers:
  - url: http://127.0.0.1:8080
    description: the default listen address
security:
  - bearer: []
tags:
  - name: service
    description: health, readiness, version, metrics
  - name: scene
    description: the scene the server plans in; every change bumps its version
  - name: plans
    description: planning requests and their results
  - name: checks
    description: geometric queries for integration and debugging
  - name: execution
    description: plan execution on robots and sensing over DDS (kvp-server --dds-domain N)
  - name: viewer
    description: the web viewer (/ui) and the events it listens to (docs/viewer.md)
paths:
  /v1/health:
    get:
      tags: [service]
      operationId: getHealth
      summary: The server is alive (answers while the scene still loads)
      security: []
      responses:
        '200':
          description: alive
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status: {type: string, enum: [ok]}
        '405': {$ref: '#/components/responses/Error'}
  /v1/ready:
    get:
      tags: [service]
      operationId: getReady
      summary: The scene is loaded and its volumes prepared
      security: []
      responses:
        '200':
          description: ready to plan
          content:
            application/json:
              schema:
                type: object
                required: [ready, replica, scene]
                properties:
                  ready: {type: boolean}
                  replica: {type: string, description: "the id of the replica that answers (--replica-id)"}
                  scene:
                    nullable: true
                    type: object
                    properties:
                      name: {type: string}
                      version: {type: integer}
        '405': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/version:
    get:
      tags: [service]
      operationId: getVersion
      summary: Server version and optional features
      responses:
        '200':
          description: the version
          content:
            application/json:
              schema:
                type: object
                required: [version, api, features]
                properties:
                  version: {type: string, example: 0.1.0}
                  api: {type: string, example: v1}
                  features:
                    type: object
                    properties:
                      scene_plans: {type: boolean}
                      checks: {type: boolean}
                      tls: {type: boolean}
        '401': {$ref: '#/components/responses/Error'}
  /v1/replicas:
    get:
      tags: [service]
      operationId: getReplicas
      summary: The replicas sharing this server's store
      description: |
        On a PostgreSQL store, every kvp-server that has used it, alive ones
        first (alive: its heartbeat is younger than lease_ms), and the plans
        queued or running in the whole cluster. A server on SQLite or memory
        lists itself alone, with "cluster" false (docs/deploy.md).
      responses:
        '200':
          description: the replicas
          content:
            application/json:
              schema:
                type: object
                required: [replicas, cluster]
                properties:
                  cluster: {type: boolean}
                  plans_in_flight: {type: integer}
                  replicas:
                    type: array
                    items:
                      type: object
                      required: [id, address, alive]
                      properties:
                        id: {type: string}
                        address: {type: string, description: "what it advertises (--advertise, else --listen)"}
                        alive: {type: boolean}
                        seen_ms: {type: integer, nullable: true, description: "its last heartbeat, in ms since the epoch"}
        '401': {$ref: '#/components/responses/Error'}
  /metrics:
    get:
      tags: [service]
      operationId: getMetrics
      summary: Prometheus metrics (text format 0.0.4)
      description: |
        Requests by route pattern, method and status; request latency
        histograms; plans by status and their duration; plans in flight;
        scene version; extern calls, cache hits and cache entries of the
        current scene session.
      responses:
        '200':
          description: metrics
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Error'}
  /v1/scene:
    get:
      tags: [scene]
      operationId: getScene
      summary: The current scene document and its version
      responses:
        '200':
          description: the scene; file paths in it are absolute
          content:
            application/json:
              schema:
                type: object
                required: [version, name, scene]
                properties:
                  version: {type: integer, minimum: 1}
                  name: {type: string}
                  scene: {$ref: '#/components/schemas/SceneDocument'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    put:
      tags: [scene]
      operationId: putScene
      summary: Replace the scene
      description: |
        Every file the document names (URDFs, package paths, meshes) must lie
        inside the server's model roots, after resolving symbolic links;
        paths with `..` are refused (403). The new scene's version is one
        more than the old one's.
      parameters:
        - name: base
          in: query
          required: false
          description: folder inside the model roots that relative paths resolve against (default the first root)
          schema: {type: string}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SceneDocument'}
      responses:
        '200':
          description: the scene is replaced
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SceneVersion'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
  /v1/scenes:
    get:
      tags: [scene]
      operationId: listScenes
      summary: Every scene by name, with its newest version
      description: |
        "default" is the scene of /v1/scene (the robots', executed); the others
        are named scenes (other cells), planned on with "scene" in a plan
        request. On a PostgreSQL store, every replica's.
      responses:
        '200':
          description: the scenes, sorted by name
          content:
            application/json:
              schema:
                type: object
                required: [scenes]
                properties:
                  scenes:
                    type: array
                    items:
                      type: object
                      required: [name, version]
                      properties:
                        name: {type: string}
                        version: {type: integer, nullable: true, description: "null: none stored yet"}
        '401': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/scenes/{name}:
    parameters:
      - name: name
        in: path
        required: true
        description: "1 to 64 letters, digits, '_', '-' or '.' (not first); default: the scene of /v1/scene"
        schema: {type: string, pattern: '^[A-Za-z0-9_-][A-Za-z0-9_.-]{0,63}$'}
    get:
      tags: [scene]
      operationId: getNamedScene
      summary: A named scene's document and its version (as GET /v1/scene)
      responses:
        '200':
          description: the scene
          content:
            application/json:
              schema:
                type: object
                required: [version, name, scene]
                properties:
                  version: {type: integer, minimum: 1}
                  name: {type: string}
                  scene: {$ref: '#/components/schemas/SceneDocument'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
    put:
      tags: [scene]
      operationId: putNamedScene
      summary: Make or replace a named scene (as PUT /v1/scene)
      parameters:
        - name: base
          in: query
          required: false
          description: folder inside the model roots that relative paths resolve against (default the first root)
          schema: {type: string}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SceneDocument'}
      responses:
        '200':
          description: the scene is made (version 1) or replaced
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SceneVersion'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
  /v1/scene/volumes:
    get:
      tags: [scene]
      operationId: getSceneVolumes
      summary: The convex volumes the planner uses
      description: |
        Every obstacle, every object at its pose and every manipulator at
        home, as the convex hulls collision checking uses (meshes decomposed,
        primitives exact), in the world frame: each hull's vertices (metres,
        to 0.1 mm) and its outward triangles (counter-clockwise seen from
        outside). For viewers.
      responses:
        '200':
          description: the volumes of the current scene snapshot
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SceneVolumes'}
        '401': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/scene/objects:
    post:
      tags: [scene]
      operationId: addSceneObject
      summary: Add an object to the scene
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SceneObject'}
      responses:
        '201':
          description: added
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ObjectReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/scene/objects/{id}:
    parameters:
      - name: id
        in: path
        required: true
        description: the object's name
        schema: {type: string}
    patch:
      tags: [scene]
      operationId: patchSceneObject
      summary: Move an object or change its known attributes
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/ObjectChange'}
      responses:
        '200':
          description: changed
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ObjectReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
    delete:
      tags: [scene]
      operationId: deleteSceneObject
      summary: Remove an object
      responses:
        '200':
          description: removed
          content:
            application/json:
              schema: {$ref: '#/components/schemas/SceneVersion'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /v1/plan:
    post:
      tags: [plans]
      operationId: createPlan
      summary: Plan a domain on a problem text or on the scene
      description: |
        With `wait: true` (default) the reply is the finished plan. With
        `wait: false` the reply is 202 with the plan id; the plan runs on the
        server's worker pool and `GET /v1/plans/{id}` reports it. Past the
        server's cap on concurrent plans the reply is 429.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/PlanRequest'}
      responses:
        '200':
          description: the plan has finished (any status)
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PlanReply'}
        '202':
          description: the plan is queued
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PlanReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '422': {$ref: '#/components/responses/Error'}
        '429': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/plans:
    get:
      tags: [plans]
      operationId: listPlans
      summary: The plans kept in memory, newest first
      responses:
        '200':
          description: the plans
          content:
            application/json:
              schema:
                type: object
                required: [plans]
                properties:
                  plans:
                    type: array
                    items:
                      type: object
                      required: [plan_id, state, status, scene]
                      properties:
                        plan_id: {type: string}
                        state: {type: string, enum: [queued, running, done]}
                        status: {type: string, nullable: true, description: 'once done: solved, unsolvable, ...'}
                        scene: {type: boolean, description: a finished plan on the scene (with motions)}
        '401': {$ref: '#/components/responses/Error'}
  /v1/plans/{id}/motions/{motion}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
      - name: motion
        in: path
        required: true
        description: the motion's index (node_motions of the plan maps action nodes to it)
        schema: {type: integer, minimum: 0}
    get:
      tags: [plans, viewer]
      operationId: getPlanMotion
      summary: One motion of a scene plan, with its swept volume
      parameters:
        - name: frames
          in: query
          required: false
          description: the arm's links at this many configurations along its moves (for playing it back)
          schema: {type: integer, minimum: 0, maximum: 60, default: 0}
      responses:
        '200':
          description: the motion
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PlanMotion'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/events:
    get:
      tags: [viewer]
      operationId: getEvents
      summary: What changes, pushed as Server-Sent Events
      description: |
        A text/event-stream that stays open. Events, each `data:` one JSON
        line: `robots` (as GET /v1/robots; `{"robots": [], "dds": false}`
        without DDS), at most 10 a second; `execution` (the running, else the
        latest execution as GET /v1/executions/{id} answers it, with
        `trace_length` instead of `trace` and `running_nodes`, the action
        nodes begun and not ended) whenever it changes; `plan`
        (`{plan_id, state, status}` of the newest plan) when it changes;
        `arms` (`{"arms": [{name, hulls}]}`: the arms' links where the live
        joint states have them) when they move, at most 5 a second. A comment
        line every 10 s keeps an idle stream open. At most 16 streams at once.
      responses:
        '200':
          description: the event stream
          content:
            text/event-stream:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Error'}
        '429': {$ref: '#/components/responses/Error'}
  /ui:
    get:
      tags: [viewer]
      operationId: getViewer
      summary: The web viewer (also at /ui/; its files under /ui/{file})
      security: []
      description: |
        The viewer's page (docs/viewer.md): the scene's volumes in 3D, a
        plan (`?plan=ID`, else the newest), its timing and extern calls, the
        live execution and robots. 404 with a page saying how to build it
        when the viewer's files are not installed.
      responses:
        '200':
          description: the page
          content:
            text/html:
              schema: {type: string}
        '404':
          description: the viewer is not installed here (a page that says so)
          content:
            text/html:
              schema: {type: string}
  /ui/{file}:
    parameters:
      - {name: file, in: path, required: true, schema: {type: string, pattern: '^[A-Za-z0-9_-][A-Za-z0-9._-]*$'}}
    get:
      tags: [viewer]
      operationId: getViewerFile
      summary: One of the viewer's files (viewer.js, viewer.css)
      security: []
      responses:
        '200':
          description: the file
          content:
            text/javascript: {schema: {type: string}}
            text/css: {schema: {type: string}}
        '404': {$ref: '#/components/responses/Error'}
  /ui/vendor/{file}:
    parameters:
      - {name: file, in: path, required: true, schema: {type: string, pattern: '^[A-Za-z0-9_-][A-Za-z0-9._-]*$'}}
    get:
      tags: [viewer]
      operationId: getViewerVendorFile
      summary: A library the viewer loads (three.js, from npm at build time)
      security: []
      responses:
        '200':
          description: the file
          content:
            text/javascript: {schema: {type: string}}
        '404': {$ref: '#/components/responses/Error'}
  /v1/plans/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
    get:
      tags: [plans]
      operationId: getPlan
      summary: A plan's state and, once done, its result
      parameters:
        - name: format
          in: query
          required: false
          schema: {type: string, enum: [json, text, dot], default: json}
      responses:
        '200':
          description: the plan (JSON), or its tree as text or Graphviz dot
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PlanReply'}
            text/plain:
              schema: {type: string}
            text/vnd.graphviz:
              schema: {type: string}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
    delete:
      tags: [plans]
      operationId: cancelPlan
      summary: Cancel a queued or running plan
      responses:
        '200':
          description: cancelled (or already finished)
          content:
            application/json:
              schema:
                type: object
                required: [plan_id, cancelled]
                properties:
                  plan_id: {type: string}
                  cancelled:
                    type: boolean
                    description: false if the plan had already finished
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /v1/check:
    post:
      tags: [checks]
      operationId: check
      summary: A geometric query on the current scene
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/CheckRequest'}
      responses:
        '200':
          description: the answer
          content:
            application/json:
              schema: {$ref: '#/components/schemas/CheckReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '503': {$ref: '#/components/responses/Error'}
  /v1/execute:
    post:
      tags: [execution]
      operationId: execute
      summary: Execute a solved scene plan on the robots
      description: |
        The plan must be a solved plan on the scene (`"problem": "scene"`).
        One execution runs at a time (the robots are shared): another one
        while it runs is a 409, as is a server without DDS. Replicas on one
        PostgreSQL store count as one: a 409 names the replica whose
        execution runs. A plan another replica made is planned again here
        first (the same request on the same scene version gives the same
        plan); a 409 says when the scene has changed since, or the plan came
        out otherwise.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [plan_id]
              additionalProperties: false
              properties:
                plan_id: {type: string}
                speed:
                  type: number
                  description: time scale of the trajectories, (0, 1000]; above 1 only for simulated robots
                  default: 1
      responses:
        '202':
          description: the execution has started
          content:
            application/json:
              schema:
                type: object
                required: [execution_id, plan_id, state]
                properties:
                  execution_id: {type: string}
                  plan_id: {type: string}
                  state: {type: string}
                  warnings:
                    type: array
                    items: {type: string}
                    description: e.g. a plan with no motions, which commands no robot
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/executions/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
    get:
      tags: [execution]
      operationId: getExecution
      summary: An execution's state, current node and timestamped trace
      responses:
        '200':
          description: the execution
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Execution'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/executions/{id}/cancel:
    parameters:
      - name: id
        in: path
        required: true
        schema: {type: string}
    post:
      tags: [execution]
      operationId: cancelExecution
      summary: Cancel a running execution (every robot is stopped)
      responses:
        '200':
          description: cancelled (false - it had already ended; nothing changes)
          content:
            application/json:
              schema:
                type: object
                required: [execution_id, cancelled]
                properties:
                  execution_id: {type: string}
                  cancelled: {type: boolean}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/sense:
    post:
      tags: [execution]
      operationId: sense
      summary: A sensed value posted by a person for a running execution
      description: |
        The value answers the fluent when the execution reaches (or waits at)
        the branch on it, before detections and sense requests.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [execution_id, fluent, value]
              additionalProperties: false
              properties:
                execution_id: {type: string}
                fluent: {type: string, description: 'e.g. isEmptyBottle(bottle0)'}
                value:
                  description: '"true", "false" (or a boolean), or a function value'
                  oneOf:
                    - {type: string}
                    - {type: boolean}
      responses:
        '202':
          description: the value is recorded
          content:
            application/json:
              schema:
                type: object
                required: [execution_id, fluent, value]
                properties:
                  execution_id: {type: string}
                  fluent: {type: string}
                  value: {type: string}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/robots:
    get:
      tags: [execution]
      operationId: getRobots
      summary: Every robot heard from over DDS, its latest joint state and whether it is live
      responses:
        '200':
          description: the robots
          content:
            application/json:
              schema:
                type: object
                required: [robots]
                properties:
                  robots:
                    type: array
                    items:
                      type: object
                      required: [robot, live]
                      properties:
                        robot: {type: string}
                        live: {type: boolean}
                        age: {type: number, description: s since the latest state sample arrived}
                        stamp_ns: {type: integer}
                        samples: {type: integer}
                        joints:
                          type: array
                          items:
                            type: object
                            properties:
                              name: {type: string}
                              position: {type: number}
                              velocity: {type: number}
        '401': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/robots/home:
    post:
      tags: [execution]
      operationId: homeRobots
      summary: Bring every arm that is not at home there, from its live joint state
      description: >-
        After a failed or cancelled execution an arm may stand between places. For every arm not
        at home, a path from its live joint state to home, free of the static world and of the
        other arms, runs as an execution of its own (plan_id "home"); on success the next plan
        starts the arms at home.
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                speed:
                  type: number
                  description: time scale of the trajectories, (0, 1000]; above 1 only for simulated robots
                  default: 1
      responses:
        '200':
          description: every arm is home already; nothing moves
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MoveReply'}
        '202':
          description: the execution that brings the arms home
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MoveReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/robots/{robot}/move:
    post:
      tags: [execution]
      operationId: moveRobot
      summary: Move a robot's arms to joint positions, from its live joint state
      description: >-
        A path from the live joint state to the target (joints not named stay), free of the static
        world and of the other arms, planned with the motion planner, timed as a quintic trajectory
        and run as an execution of its own (plan_id "move"). An arm moved elsewhere than home stands
        at no place afterwards: POST /v1/robots/home before the next plan.
      parameters:
        - {name: robot, in: path, required: true, schema: {type: string}}
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [joints]
              properties:
                joints:
                  type: object
                  minProperties: 1
                  additionalProperties: {type: number}
                  description: joint name -> position (rad or m), within the joint's limits
                speed:
                  type: number
                  description: time scale of the trajectories, (0, 1000]; above 1 only for simulated robots
                  default: 1
      responses:
        '200':
          description: the arms are there already; nothing moves
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MoveReply'}
        '202':
          description: the execution that moves the arms
          content:
            application/json:
              schema: {$ref: '#/components/schemas/MoveReply'}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /v1/knowledge:
    get:
      tags: [execution]
      operationId: getKnowledge
      summary: The objects vision has reported (pose, attributes)
      responses:
        '200':
          description: the objects seen
          content:
            application/json:
              schema:
                type: object
                required: [objects]
                properties:
                  invalid_samples: {type: integer, description: DDS samples dropped as malformed}
                  dropped_samples: {type: integer, description: "DDS state samples, detected objects and attributes dropped because the world model is full (at most 64 robots, 1024 objects, 64 attributes per object)"}
                  forgotten_entries: {type: integer, description: "robots (no longer live, never commanded) and objects (unseen for 60 s) forgotten to make room in a full world model"}
                  reader_renewals: {type: integer, description: "DDS readers renewed because a flood of names took all their instances (docs/dds.md)"}
                  objects:
                    type: array
                    items:
                      type: object
                      required: [object]
                      properties:
                        object: {type: string}
                        type: {type: string}
                        sensor: {type: string}
                        age: {type: number, description: s since last detected}
                        confidence: {type: number}
                        pose:
                          type: object
                          properties:
                            position:
                              type: array
                              items: {type: number}
                            orientation:
                              type: array
                              items: {type: number}
                        attributes:
                          type: object
                          additionalProperties: {type: string}
        '401': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: required on every route but health and ready when the server has a token
  responses:
    Error:
      description: an error
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, where]
          properties:
            code:
              type: string
              description: |
                parse, validation (400); unauthorized (401); forbidden (403);
                not_found (404); method_not_allowed (405); conflict (409);
                too_large (413); type, unsupported (422); too_many_requests
                (429); internal, io (500); unavailable (503)
            message: {type: string}
            where:
              nullable: true
              type: object
              properties:
                path: {type: string, description: 'JSON path in the request body, or the text field'}
                file: {type: string}
                line: {type: integer}
                column: {type: integer}
    Pose:
      type: object
      required: [position]
      additionalProperties: false
      properties:
        position:
          type: array
          items: {type: number}
          minItems: 3
          maxItems: 3
        orientation:
          type: array
          description: unit quaternion [qx, qy, qz, qw]
          items: {type: number}
          minItems: 4
          maxItems: 4
    SceneDocument:
      type: object
      description: a scene as in api/schemas/scene.schema.json
      required: [name]
      additionalProperties: true
      properties:
        name: {type: string}
    SceneVersion:
      type: object
      required: [version]
      properties:
        version: {type: integer, minimum: 1}
        name: {type: string}
    SceneObject:
      type: object
      required: [name, type]
      additionalProperties: false
      properties:
        name: {type: string}
        type: {type: string}
        at: {type: string, description: a named location}
        pose: {$ref: '#/components/schemas/Pose'}
        attributes:
          type: object
          additionalProperties: {type: boolean}
    ObjectChange:
      type: object
      additionalProperties: false
      properties:
        at: {type: string}
        pose: {$ref: '#/components/schemas/Pose'}
        attributes:
          type: object
          additionalProperties: {type: boolean}
    ObjectReply:
      type: object
      required: [version, object]
      properties:
        version: {type: integer}
        object: {$ref: '#/components/schemas/SceneObject'}
    PlanRequest:
      type: object
      required: [domain]
      additionalProperties: false
      properties:
        domain:
          type: string
          description: |
            domain text (KVP notation, PKS XML or PDDL; anything with a space or
            newline), a domain name (NAME/domain.kvp or domains/NAME/domain.kvp
            in a model root, never both), or a path inside the model roots
        problem:
          type: string
          description: problem text or path, or "scene" to plan on the server's scene; absent when the domain text holds the problem
        anytime_ms:
          type: integer
          minimum: 0
          default: 0
          description: |
            once a plan is found, search on this long (within the plan's
            timeout) for one whose longest branch is shorter, with the same
            search bounded one below; the shortest is kept (stats.anytime)
        scene:
          type: string
          description: |
            scene plans only: the named scene to plan on (/v1/scenes/{name});
            default: the scene of /v1/scene. Plans on other scenes are not
            executed here.
        goal:
          type: string
          description: a goal in KVP notation, for a problem that has none
        stay_unless:
          type: string
          description: |
            scene plans only: a unary predicate p (e.g. isEmptyBottle); every object
            on the bar that p applies to ends where it stands unless known p (the
            goal gets K(getObjectLocation(o) = its place) | K(p(o)) per object)
        prior:
          type: object
          additionalProperties: {type: number, minimum: 0, maximum: 1}
          description: |
            scene plans only: the chance that a sensed atom is true, by atom
            ("isEmptyBottle(bottle0)") or predicate ("isEmptyBottle"), for the
            expected motion time in cost; other outcomes are equally likely
        search:
          type: string
          enum: [auto, dfs, bfs, best, world]
          default: auto
          description: |
            auto: dfs (goal conjuncts one at a time, then the whole goal), and for
            a PDDL problem the world search where the knowledge level finds no plan;
            world: over explicit belief states (PDDL text only)
        limits:
          type: object
          additionalProperties: false
          properties:
            max_nodes: {type: integer, minimum: 1}
            timeout_ms: {type: integer, minimum: 1}
            max_depth: {type: integer, minimum: 1}
        wait:
          type: boolean
          default: true
        validate:
          type: boolean
          default: true
          description: replay the plan found before answering
        arrange:
          type: boolean
          default: true
          description: |
            scene plans: arrange the plan for the arms at once (sensing first, an arm's episodes
            reordered where that shortens a branch; docs/schedule.md); false keeps the order found
        reorder:
          type: boolean
          default: true
          description: |
            auto search: the improvement pass also re-orders the plan around sensing so that fewer
            moves that only reposition an arm (parks) are needed: fewer actions, the same motion
            time (docs/language.md 4.5a; stats.improved.reordered counts the actions saved);
            false keeps the order the search found
    SceneVolumes:
      type: object
      required: [version, volumes]
      properties:
        version: {type: integer, description: the scene snapshot}
        volumes:
          type: array
          items:
            type: object
            required: [kind, name, hulls]
            properties:
              kind: {type: string, enum: [obstacle, object, arm]}
              name: {type: string, description: "the obstacle's, object's or manipulator's"}
              type: {type: string, description: an object's type}
              hulls:
                type: array
                items: {$ref: '#/components/schemas/Hull'}
    Hull:
      type: object
      description: one convex hull, in the world frame (metres, to 0.1 mm)
      required: [vertices, triangles]
      properties:
        vertices:
          type: array
          items: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        triangles:
          type: array
          description: indices into vertices, counter-clockwise seen from outside
          items: {type: array, items: {type: integer, minimum: 0}, minItems: 3, maxItems: 3}
    PlanMotion:
      type: object
      description: one motion of a scene plan, for a viewer
      required: [motion, action, manipulator, robot, from, to, seconds, joint_names, moves, swept]
      properties:
        motion: {type: integer, description: its index in the plan's motions}
        action: {type: string}
        manipulator: {type: string}
        robot: {type: string}
        from: {type: string, description: 'a location, or the home constant'}
        to: {type: string}
        seconds: {type: number, description: the moves as quintic trajectories}
        joint_names: {type: array, items: {type: string}}
        moves:
          type: array
          description: each move's path, chain configurations in joint_names order
          items: {type: array, items: {type: array, items: {type: number}}}
        frames:
          type: array
          description: with ?frames=N, the arm's hulls at N configurations evenly along its moves
          items: {type: array, items: {$ref: '#/components/schemas/Hull'}}
        swept:
          type: object
          description: |
            the arm's swept volume out from home to the motion's place and
            back (the volume the planner checks against the other arm's),
            in the scene as it is now; no hulls when that place is home
          required: [hulls]
          properties:
            hulls: {type: array, items: {$ref: '#/components/schemas/Hull'}}
    Schedule:
      type: object
      description: |
        scene plans with timed motions: the actions with the arms at once
        (docs/schedule.md). Per branch (root to leaf, its sensed outcomes),
        each action's start and end in seconds from the branch's start, the
        actions it waits for, the makespan and the sequential duration.
      required: [branch_count, worst_makespan_s, worst_sequential_s, branches]
      properties:
        branch_count: {type: integer, description: branches of the plan (more than listed when capped)}
        worst_makespan_s: {type: number, description: the longest makespan of a branch}
        worst_sequential_s: {type: number, description: that branch's duration one action at a time}
        overlapping_pairs: {type: integer}
        volumes_met: {type: integer, description: pairs of different arms' actions whose swept volumes meet}
        time_separated: {type: integer, description: "of those, the pairs that overlap in time, kept apart by their timing"}
        volume_waits: {type: integer, description: times an action waited for another arm's volume}
        slack_s: {type: number, description: "how far a timed overlap may drift from its planned offset, either way"}
        episode_swaps: {type: integer, description: "the plan arranged for the arms at once: one arm's episodes swapped"}
        plan_order_makespan_s: {type: number, description: the slowest branch's makespan in the plan's own order}
        kept_in_plan_order: {type: string, description: "why the plan was not arranged (empty when it was, or not tried)"}
        branches:
          type: array
          items:
            type: object
            required: [outcomes, makespan_s, sequential_s, actions]
            properties:
              outcomes:
                type: array
                items:
                  type: object
                  properties:
                    fact: {type: string}
                    outcome: {type: string}
              makespan_s: {type: number}
              sequential_s: {type: number}
              actions:
                type: array
                items:
                  type: object
                  required: [node, call, arm, start_s, end_s, after]
                  properties:
                    node: {type: integer, description: the plan node}
                    call: {type: string}
                    arm: {type: string, description: the manipulator; empty for an action without motion}
                    start_s: {type: number}
                    end_s: {type: number}
                    after: {type: array, items: {type: integer}, description: the nodes whose end it waits for}
                    timed_with:
                      type: array
                      items: {type: integer}
                      description: |
                        earlier-starting actions of other arms whose swept volumes meet this one's: it
                        overlaps them only at its planned offset (start_s difference, within slack_s)
    PlanReply:
      type: object
      required: [plan_id, state]
      properties:
        plan_id: {type: string}
        state:
          type: string
          enum: [queued, running, done]
        replica:
          type: string
          description: on a shared store, the replica that plans (or planned) it
        status:
          type: string
          enum: [solved, unsolvable, limit, cancelled, error]
        plan:
          nullable: true
          type: object
          description: the plan tree (api/schemas/plan.schema.json)
        stats:
          type: object
          description: search effort, extern calls and the timing breakdown
        cost:
          type: object
          description: |
            scene plans with motions: the motion time in seconds (quintic
            trajectories at the arms' limits), on the worst branch and expected
            over the sensed outcomes (uniform, or the request's prior)
          properties:
            worst_s: {type: number}
            expected_s: {type: number}
        motions:
          type: array
          description: scene plans only; the motion of each physical action (its time in seconds)
          items: {type: object}
        schedule:
          $ref: '#/components/schemas/Schedule'
        warnings:
          type: array
          description: what to know of the plan (e.g. a domain whose actions carry no motions on a scene)
          items: {type: string}
        error:
          type: object
          description: status error (a plan that failed on the worker)
    CheckRequest:
      type: object
      required: [query]
      properties:
        query:
          type: string
          enum: [reachable, hands_clear, in_view, swept_volume]
        location: {type: string}
        manipulator: {type: string}
        moving: {type: string}
        to: {type: string}
        other: {type: string}
        other_at: {type: string}
        target: {type: string}
        sensor: {type: string}
    CheckReply:
      type: object
      required: [query]
      properties:
        query: {type: string}
        scene_version: {type: integer}
        reachable: {type: boolean}
        reason: {type: string}
        path:
          type: array
          description: joint configurations, home ... approach, grasp, retreat (rad or m)
          items:
            type: array
            items: {type: number}
        clear: {type: boolean}
        in_view: {type: boolean}
        bodies:
          type: array
          description: swept volume as convex bodies (world frame, metres)
          items:
            type: object
            properties:
              points:
                type: array
                items:
                  type: array
                  items: {type: number}
    MoveReply:
      type: object
      required: [execution_id, moving, unmoved]
      properties:
        execution_id:
          type: string
          nullable: true
          description: the execution moving the arms; null when every arm is there already
        state: {type: string, enum: [running]}
        moving:
          type: array
          items: {type: string}
          description: the manipulators it moves, in the order they move
        unmoved:
          type: array
          items: {type: string}
          description: the manipulators already there
    Execution:
      type: object
      required: [execution_id, plan_id, state]
      description: engine/execution/README.md describes the trace
      properties:
        execution_id: {type: string}
        plan_id: {type: string, description: 'the plan it runs, or "home" or "move" (POST /v1/robots/home, /v1/robots/{robot}/move)'}
        speed: {type: number}
        state:
          type: string
          enum: [pending, running, succeeded, failed, cancelled, interrupted]
          description: interrupted - kvp-server stopped while it ran (read from the store after the restart)
        reason: {type: string}
        robots:
          type: array
          items: {type: string}
          description: the robots this execution may command (those of its scene)
        warnings:
          type: array
          items: {type: string}
          description: e.g. a plan with no motions, which commands no robot
        current_node: {type: integer}
        leaf: {type: integer}
        replans: {type: integer}
        duration: {type: number, description: s}
        makespan:
          type: number
          description: s from the first action's start to the last action's end (arms at once, docs/schedule.md)
        sequential_duration:
          type: number
          description: s, the sum of the actions' durations (what one action at a time would take)
        sensed:
          type: object
          additionalProperties: {type: string}
        trace:
          type: array
          items:
            type: object
            properties:
              t: {type: number, description: s since the execution started}
              stamp_ns: {type: integer}
              kind: {type: string, description: 'action (it starts), ended, move, moved, gripper, sensed, branch, ...'}
              node: {type: integer}
              text: {type: string}
              robot: {type: string}
              command_id: {type: string}
              value: {type: string}
              source: {type: string}
              duration: {type: number}
