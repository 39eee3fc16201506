# Scales the Deployment on CPU: synthesis is CPU-bound (the tessellation and Draco encoding),
# so 70% of the requested CPU is the signal. Needs the metrics-server.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: pdeface
  labels: {app.kubernetes.io/name: pdeface}
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: pdeface
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - {type: Pods, value: 1, periodSeconds: 60}
    scaleUp:
      policies:
        - {type: Percent, value: 100, periodSeconds: 30}
