# ClusterIP Service in front of the pdeface pods; only Ready pods (readinessProbe /readyz)
# receive traffic. Put an Ingress or a LoadBalancer in front of it to expose it.
apiVersion: v1
kind: Service
metadata:
  name: pdeface
  labels: {app.kubernetes.io/name: pdeface}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: pdeface}
  ports:
    - {name: http, port: 80, targetPort: http, protocol: TCP}
