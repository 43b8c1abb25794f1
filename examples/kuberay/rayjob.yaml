# A KubeRay RayJob that bakes a whole asset library with facetlod.ray (docs/scale-out.md).
#
#   kubectl apply -f examples/kuberay/rayjob.yaml
#   kubectl logs -f job/facetlod-bake        # the progress bar and the closing summary
#
# The image: Ray's own image with the facetlod wheel installed (`pip wheel ./python` on a
# build machine, then `pip install facetlod-*.whl` in the image; the wheel is abi3, one for
# every CPython >= 3.9). /assets and /tables are one ReadWriteMany volume that every pod
# mounts at the same path: each task reads its asset and writes its table atomically there.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: facetlod-bake
spec:
  entrypoint: >-
    python -m facetlod.ray /library/assets /library/tables
    --config /library/bake.toml --max-retries 3 --summary-json /library/tables/summary.json
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 3600
  backoffLimit: 0
  rayClusterSpec:
    rayVersion: "2.40.0"
    headGroupSpec:
      # The head only schedules: no bake tasks on it.
      rayStartParams:
        num-cpus: "0"
      template:
        spec:
          containers:
            - name: ray-head
              image: registry.example.invalid/facetlod-ray:0.1.0   # ray 2.40.0 + the facetlod wheel
              resources:
                requests: { cpu: "1", memory: 4Gi }
                limits: { cpu: "2", memory: 4Gi }
              volumeMounts:
                - { name: library, mountPath: /library }
          volumes:
            - name: library
              persistentVolumeClaim: { claimName: facetlod-library }
    workerGroupSpecs:
      - groupName: bakers
        replicas: 8
        minReplicas: 0
        maxReplicas: 64
        # One task per CPU (bake_all's num_cpus=1); a default bake peaks near 1 GiB per task.
        rayStartParams: {}
        template:
          spec:
            containers:
              - name: ray-worker
                image: registry.example.invalid/facetlod-ray:0.1.0
                resources:
                  requests: { cpu: "8", memory: 16Gi }
                  limits: { cpu: "8", memory: 16Gi }
                volumeMounts:
                  - { name: library, mountPath: /library }
            volumes:
              - name: library
                persistentVolumeClaim: { claimName: facetlod-library }
---
# The shared volume (any ReadWriteMany storage class: NFS, CephFS, EFS, Filestore …).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: facetlod-library
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 200Gi
