# toonwater on Kubernetes: API nodes as a StatefulSet (stable names: each restores the
# sessions it checkpointed), workers as a Deployment (scale it to the farm you want).
# Needs a Secret `toonwater-farm` with DATABASE_URL, STORE_URL and the AWS_* keys, and a
# Secret `toonwater-tokens` with a `tokens` file (`toonwater token NAME [admin]`).
#   kubectl create secret generic toonwater-farm \
#     --from-literal=TOONWATER_DATABASE_URL=postgres://user:pass@db/toonwater \
#     --from-literal=TOONWATER_STORE_URL=s3://my-bucket/toonwater \
#     --from-literal=AWS_REGION=eu-west-1 --from-literal=AWS_ACCESS_KEY_ID=… \
#     --from-literal=AWS_SECRET_ACCESS_KEY=…
#   kubectl apply -f deploy/k8s/farm.yaml
apiVersion: apps/v1
kind: StatefulSet
metadata: { name: toonwater-api }
spec:
  serviceName: toonwater-api
  replicas: 2
  selector: { matchLabels: { app: toonwater-api } }
  template:
    metadata: { labels: { app: toonwater-api } }
    spec:
      containers:
        - name: api
          image: toonwater:latest
          args: ["serve", "--addr", "0.0.0.0:8080", "--tokens", "/etc/toonwater/tokens"]
          env:
            # The pod name (toonwater-api-0, -1, …) is the node name: stable across restarts.
            - name: TOONWATER_NODE_NAME
              valueFrom: { fieldRef: { fieldPath: metadata.name } }
          envFrom: [{ secretRef: { name: toonwater-farm } }]
          ports: [{ containerPort: 8080 }]
          readinessProbe: { httpGet: { path: /healthz, port: 8080 } }
          volumeMounts: [{ name: tokens, mountPath: /etc/toonwater, readOnly: true }]
      volumes:
        - name: tokens
          secret: { secretName: toonwater-tokens }
---
apiVersion: v1
kind: Service
metadata: { name: toonwater-api }
spec:
  selector: { app: toonwater-api }
  ports: [{ port: 8080, targetPort: 8080 }]
---
apiVersion: apps/v1
kind: Deployment
metadata: { name: toonwater-worker }
spec:
  replicas: 8
  selector: { matchLabels: { app: toonwater-worker } }
  template:
    metadata: { labels: { app: toonwater-worker } }
    spec:
      # Crash-only: a killed pod's task is redone by another worker once its lease runs out.
      terminationGracePeriodSeconds: 120
      containers:
        - name: worker
          image: toonwater:latest
          args: ["worker"]
          env:
            - name: TOONWATER_WORKER_NAME
              valueFrom: { fieldRef: { fieldPath: metadata.name } }
          envFrom: [{ secretRef: { name: toonwater-farm } }]
          resources:
            requests: { cpu: "2", memory: 2Gi }
