# An example kvp-server configuration (every key: kvp-server --help). Keys
# set here are overridden by KVP_<KEY> variables and by flags.
listen: 0.0.0.0:8080
model_roots: [/opt/kvp/models]
scene: /opt/kvp/models/bartender/scene.json
# One server: the SQLite store in the state folder (the default). Replicas:
# one PostgreSQL database for all of them, each with its own replica_id.
# store: postgres://kvp@db.example:5432/kvp
# replica_id: kvp-1
# advertise: 10.0.0.11:8080
lease_ms: 10000
plan_threads: 2
max_concurrent_plans: 64
log_format: json
# dds_domain: 0
