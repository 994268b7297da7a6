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
          readinessProbe:
            exec:
              command: ["/usr/local/bin/lightbox-server", "health", "--address", "localhost:7443",
                        "--ca", "/etc/lightbox/tls/ca.pem", "--token-file", "/etc/lightbox/tls/token"]
            periodSeconds: 5
          livenessProbe:
            exec:
              command: ["/usr/local/bin/lightbox-server", "health", "--address", "localhost:7443",
                        "--ca", "/etc/lightbox/tls/ca.pem", "--token-file", "/etc/lightbox/tls/token"]
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests: {cpu: "2", memory: 4Gi}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: lightbox-data}
        - name: tls
          secret: {secretName: lightbox-tls, defaultMode: 0400}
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
