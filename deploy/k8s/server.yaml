apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lightbox-data
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 200Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbox-server
  labels: {app: lightbox, role: server}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one server owns the data volume and the display outputs
  selector:
    matchLabels: {app: lightbox, role: server}
  template:
    metadata:
      labels: {app: lightbox, role: server}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999, fsGroup: 999}
      automountServiceAccountToken: false
      containers:
        - name: server
          image: lightbox:latest
          args: ["--cluster", "/etc/lightbox/cluster.json"]
          ports:
            - {name: grpc, containerPort: 7443}
          volumeMounts:
            - {name: data, mountPath: /var/lib/lightbox}
            - {name: tls, mountPath: /etc/lightbox/tls, readOnly: true}
            - {name: cluster, mountPath: /etc/lightbox/cluster.json, subPath: cluster.json, readOnly: true}
          # The probe's own credential (CN=health and the "health" line of node-tokens).
          readinessProbe:
            exec:
              command: ["/usr/local/bin/lightbox-server", "health", "--address", "localhost:7443",
                        "--ca", "/etc/lightbox/tls/ca.pem", "--token-file", "/etc/lightbox/tls/health-token",
                        "--cert", "/etc/lightbox/tls/health.pem", "--key", "/etc/lightbox/tls/health.key"]
            periodSeconds: 5
          livenessProbe:
            exec:
              command: ["/usr/local/bin/lightbox-server", "health", "--address", "localhost:7443",
                        "--ca", "/etc/lightbox/tls/ca.pem", "--token-file", "/etc/lightbox/tls/health-token",
                        "--cert", "/etc/lightbox/tls/health.pem", "--key", "/etc/lightbox/tls/health.key"]
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests: {cpu: "2", memory: 4Gi}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: lightbox-data}
        - name: tls  # make-dev-ca.sh's server-secret/: server cert and key, CA cert, node-tokens, probe
          secret: {secretName: lightbox-server-tls, defaultMode: 0440}  # root:999 (fsGroup)
        - name: cluster
          configMap: {name: lightbox-cluster}
---
apiVersion: v1
kind: Service
metadata:
  name: lightbox-server
spec:
  selector: {app: lightbox, role: server}
  ports:
    - {name: grpc, port: 7443, targetPort: grpc}
