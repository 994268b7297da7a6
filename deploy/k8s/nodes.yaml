# The render nodes: one Deployment per node, one per DVI channel of a 96-projector
# HoloVizio-class display. Each mounts only its own secret (make-dev-ca.sh DIR --node NAME
# writes it to DIR/nodes/NAME: ca.pem, node.pem with CN=NAME, node.key, token), so a node
# holds no other node's credentials and no CA key; the server knows it by that credential.
# A StatefulSet cannot give each pod its own secret, hence four Deployments; add a node by
# copying one and making its secret (deploy/k8s/README.md).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbox-node-0
  labels: {app: lightbox, role: node}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one pod per credential: a second would replace the first's row
  selector:
    matchLabels: {app: lightbox, role: node, node: lightbox-node-0}
  template:
    metadata:
      labels: {app: lightbox, role: node, node: lightbox-node-0}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999, fsGroup: 999}
      automountServiceAccountToken: false
      containers:
        - name: node
          image: lightbox:latest
          command: ["/usr/local/bin/lightbox-node"]
          args: ["serve", "--name", "lightbox-node-0", "--server", "lightbox-server:7443",
                 "--ca", "/etc/lightbox/node/ca.pem", "--token-file", "/etc/lightbox/node/token",
                 "--cert", "/etc/lightbox/node/node.pem", "--key", "/etc/lightbox/node/node.key"]
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
          volumeMounts:
            - {name: credentials, mountPath: /etc/lightbox/node, readOnly: true}
          resources:
            limits: {nvidia.com/gpu: 1}
            requests: {cpu: "2", memory: 8Gi}
      volumes:
        - name: credentials  # this node's own: ca.pem, node.pem, node.key, token
          secret: {secretName: lightbox-node-0, defaultMode: 0440}  # root:999, read by the node (fsGroup)
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbox-node-1
  labels: {app: lightbox, role: node}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one pod per credential: a second would replace the first's row
  selector:
    matchLabels: {app: lightbox, role: node, node: lightbox-node-1}
  template:
    metadata:
      labels: {app: lightbox, role: node, node: lightbox-node-1}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999, fsGroup: 999}
      automountServiceAccountToken: false
      containers:
        - name: node
          image: lightbox:latest
          command: ["/usr/local/bin/lightbox-node"]
          args: ["serve", "--name", "lightbox-node-1", "--server", "lightbox-server:7443",
                 "--ca", "/etc/lightbox/node/ca.pem", "--token-file", "/etc/lightbox/node/token",
                 "--cert", "/etc/lightbox/node/node.pem", "--key", "/etc/lightbox/node/node.key"]
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
          volumeMounts:
            - {name: credentials, mountPath: /etc/lightbox/node, readOnly: true}
          resources:
            limits: {nvidia.com/gpu: 1}
            requests: {cpu: "2", memory: 8Gi}
      volumes:
        - name: credentials  # this node's own: ca.pem, node.pem, node.key, token
          secret: {secretName: lightbox-node-1, defaultMode: 0440}  # root:999, read by the node (fsGroup)
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbox-node-2
  labels: {app: lightbox, role: node}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one pod per credential: a second would replace the first's row
  selector:
    matchLabels: {app: lightbox, role: node, node: lightbox-node-2}
  template:
    metadata:
      labels: {app: lightbox, role: node, node: lightbox-node-2}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999, fsGroup: 999}
      automountServiceAccountToken: false
      containers:
        - name: node
          image: lightbox:latest
          command: ["/usr/local/bin/lightbox-node"]
          args: ["serve", "--name", "lightbox-node-2", "--server", "lightbox-server:7443",
                 "--ca", "/etc/lightbox/node/ca.pem", "--token-file", "/etc/lightbox/node/token",
                 "--cert", "/etc/lightbox/node/node.pem", "--key", "/etc/lightbox/node/node.key"]
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
          volumeMounts:
            - {name: credentials, mountPath: /etc/lightbox/node, readOnly: true}
          resources:
            limits: {nvidia.com/gpu: 1}
            requests: {cpu: "2", memory: 8Gi}
      volumes:
        - name: credentials  # this node's own: ca.pem, node.pem, node.key, token
          secret: {secretName: lightbox-node-2, defaultMode: 0440}  # root:999, read by the node (fsGroup)
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lightbox-node-3
  labels: {app: lightbox, role: node}
spec:
  replicas: 1
  strategy: {type: Recreate}  # one pod per credential: a second would replace the first's row
  selector:
    matchLabels: {app: lightbox, role: node, node: lightbox-node-3}
  template:
    metadata:
      labels: {app: lightbox, role: node, node: lightbox-node-3}
    spec:
      securityContext: {runAsNonRoot: true, runAsUser: 999, fsGroup: 999}
      automountServiceAccountToken: false
      containers:
        - name: node
          image: lightbox:latest
          command: ["/usr/local/bin/lightbox-node"]
          args: ["serve", "--name", "lightbox-node-3", "--server", "lightbox-server:7443",
                 "--ca", "/etc/lightbox/node/ca.pem", "--token-file", "/etc/lightbox/node/token",
                 "--cert", "/etc/lightbox/node/node.pem", "--key", "/etc/lightbox/node/node.key"]
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
          volumeMounts:
            - {name: credentials, mountPath: /etc/lightbox/node, readOnly: true}
          resources:
            limits: {nvidia.com/gpu: 1}
            requests: {cpu: "2", memory: 8Gi}
      volumes:
        - name: credentials  # this node's own: ca.pem, node.pem, node.key, token
          secret: {secretName: lightbox-node-3, defaultMode: 0440}  # root:999, read by the node (fsGroup)
