# pdeface-server on Kubernetes: Deployment (3 replicas to start; hpa.yaml scales 3..12).
# Build and push docker/Dockerfile as the image below (or change it to your registry's).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pdeface
  labels: {app.kubernetes.io/name: pdeface}
spec:
  replicas: 3
  revisionHistoryLimit: 3
  selector:
    matchLabels: {app.kubernetes.io/name: pdeface}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: pdeface}
    spec:
      # SIGTERM drains in-flight requests; the preStop pause lets the Service drop the pod from
      # its endpoints before the server stops accepting.
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: pdeface
          image: pdeface:latest
          imagePullPolicy: IfNotPresent
          # Bundled models from the image (/usr/local/share/pdeface/models); mount others and
          # pass --model FILE to serve them.
          args: ["--bind", "0.0.0.0", "--port", "8080"]
          env:
            # Optional: enables POST /admin/reload with this bearer token. Without the
            # Secret the variable is unset and admin routes stay closed.
            - name: PDEFACE_ADMIN_TOKEN
              valueFrom:
                secretKeyRef: {name: pdeface-admin, key: token, optional: true}
          ports:
            - {name: http, containerPort: 8080, protocol: TCP}
          # Ready once the models are loaded; alive while the server answers at all.
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 10
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          startupProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 2
            failureThreshold: 30
          lifecycle:
            preStop:
              exec: {command: ["/bin/sleep", "5"]}
          resources:
            # The HPA scales on CPU use relative to this request.
            requests: {cpu: 500m, memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tmp
          emptyDir: {sizeLimit: 64Mi}
