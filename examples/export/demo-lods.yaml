%YAML 1.1
%TAG !u! tag:unity3d.com,2011:
--- !u!205 &2050000001
# facetlod export of facetlod-demo: switch distances for L = 100.0 cd/m², observer 0.5 m (table axis), threshold 0.25, hysteresis margin 0.0
# target camera: vertical FOV 60.0°, viewport height 1080.0 px, bounding radius 1.4142135
# Paste into the prefab of the object (its LOD renderers assigned in the editor). m_Size is
# the bounding diameter in the group's local units; QualitySettings.lodBias 1.
LODGroup:
  m_ObjectHideFlags: 0
  m_CorrespondingSourceObject: {fileID: 0}
  m_PrefabInstance: {fileID: 0}
  m_PrefabAsset: {fileID: 0}
  m_GameObject: {fileID: 0}
  serializedVersion: 2
  m_LocalReferencePoint: {x: 0.0, y: 0.0, z: 0.0}
  m_Size: 2.828427
  m_FadeMode: 0
  m_AnimateCrossFading: 0
  m_LastLODIsBillboard: 0
  m_LODs:
  - screenRelativeHeight: 0.06629293
    fadeTransitionWidth: 0
    renderers: []  # facetlod-demo LOD 0 (1024 triangles)
  - screenRelativeHeight: 0.03195503
    fadeTransitionWidth: 0
    renderers: []  # facetlod-demo LOD 1 (256 triangles)
  - screenRelativeHeight: 0.027191317
    fadeTransitionWidth: 0
    renderers: []  # facetlod-demo LOD 2 (192 triangles)
  - screenRelativeHeight: 0.013882861
    fadeTransitionWidth: 0
    renderers: []  # facetlod-demo LOD 3 (160 triangles)
  - screenRelativeHeight: 0.0
    fadeTransitionWidth: 0
    renderers: []  # facetlod-demo LOD 4 (128 triangles)
  m_Enabled: 1
