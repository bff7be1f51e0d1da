apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: fuzzygrasp
# secret.yaml is left out on purpose: it holds placeholders, and applying it would overwrite the
# real grasp-auth / grasp-zenoh-certs Secrets created with kubectl (see deploy/README.md).
resources:
  - namespace.yaml
  - zenoh-config.yaml
  - router.yaml
  - service.yaml
