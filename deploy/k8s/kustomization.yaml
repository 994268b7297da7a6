apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: lightbox
resources:
  - server.yaml
  - nodes.yaml
