apiVersion: v1
kind: Service
metadata:
  name: lightbox-node
spec:
  clusterIP: None  # headless: stable per-node DNS names for the StatefulSet
  selector: {app: lightbox, role: node}
  ports: []
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: lightbox-node
  labels: {app: lightbox, role: node}
spec:
  serviceName: lightbox-node
  replicas: 4  # one per DVI channel of a 96-projector HoloVizio-class display
  podManagementPolicy: Parallel
  selector:
    matchLabels: {app: lightbox, role: node}
  template:
    metadata:
      labels: {app: lightbox, role: node}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999}
      containers:
        - name: node
          image: lightbox:latest
          command: ["/usr/local/bin/lightbox-node"]
          args: ["serve", "--name", "$(POD_NAME)", "--server", "lightbox-server:7443",
                 "--ca", "/etc/lightbox/tls/ca.pem", "--token-file", "/etc/lightbox/tls/token",
                 "--cert", "/etc/lightbox/tls/node.pem", "--key", "/etc/lightbox/tls/node.key"]
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
          volumeMounts:
            - {name: tls, mountPath: /etc/lightbox/tls, readOnly: true}
          resources:
            limits: {nvidia.com/gpu: 1}
            requests: {cpu: "2", memory: 8Gi}
      volumes:
        - name: tls
          secret: {secretName: lightbox-tls, defaultMode: 0400}
