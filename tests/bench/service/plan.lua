-- wrk script: POST /v1/plan with the body in the environment variable
-- KVP_BENCH_BODY (run.sh sets it); counts replies by status.
wrk.method = "POST"
wrk.body = os.getenv("KVP_BENCH_BODY")
wrk.headers["Content-Type"] = "application/json"
local token = os.getenv("KVP_TOKEN")
if token and token ~= "" then wrk.headers["Authorization"] = "Bearer " .. token end
