import grasp_env, onnxruntime

env = grasp_env.make(config="assets/config/robust.toml", render_mode="rgb_array")
policy = onnxruntime.InferenceSession("robust.onnx")  # learner export-policy --onnx
obs, info = env.reset(seed=7)
terminated = truncated = False
while not (terminated or truncated):
    action = policy.run(None, {"observation": obs[None]})[0][0]
    obs, reward, terminated, truncated, info = env.step(action)
env.unwrapped.save_gif("episode.gif")
print(info["outcome"], info["episode_length"], "steps, return", round(info["episode_return"], 1))
